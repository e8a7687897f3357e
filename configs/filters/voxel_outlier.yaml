# The swiftlet-house study's clean-up: voxel downsampling, then statistical outlier removal,
# its neighbour distances compared per range beyond 10 m (a fixed statistic drops most returns
# beyond 30 m, which are what holds the odometry's rotation).
filters:
  - name: voxel
    size: 0.1
  - name: statistical_outlier
    neighbors: 20
    std_ratio: 2.0
    reference_range: 10.0
