# The mower's own body and far returns cropped, then the ground removed.
filters:
  - name: crop
    min_range: 0.5
    max_range: 80.0
  - name: ransac_ground
