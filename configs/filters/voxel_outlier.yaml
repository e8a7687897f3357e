# The swiftlet-house study's clean-up: voxel downsampling, then statistical outlier removal.
filters:
  - name: voxel
    size: 0.1
  - name: statistical_outlier
    neighbors: 20
    std_ratio: 2.0
