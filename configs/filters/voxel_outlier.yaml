# The swiftlet-house study's clean-up: voxel downsampling, then statistical outlier removal,
# its neighbour distances compared per range beyond 10 m. With raw distances most returns beyond
# 30 m go, and those hold the odometry's rotation. Exponent 1.5: between a wall's spacing (1)
# and flat ground's ring spacing (2); on a simulated row it makes the median distance flat
# from 5 m to 80 m.
filters:
  - name: voxel
    size: 0.1
  - name: statistical_outlier
    neighbors: 20
    std_ratio: 2.0
    reference_range: 10.0
    range_exponent: 1.5
