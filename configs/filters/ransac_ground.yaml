# Ground removal with RANSAC planes per zone (rings × sectors around the sensor).
filters:
  - name: ransac_ground
    height_gate: 0.7
    distance: 0.1
    max_tilt_deg: 15.0
