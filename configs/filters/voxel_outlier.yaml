# The swiftlet-house study's clean-up: voxel downsampling, then statistical outlier removal,
# its neighbour distances compared per range beyond 10 m. With raw distances most returns beyond
# 30 m go, and those hold the odometry's rotation. Exponent 2: most far returns lie on the
# ground, whose rings part with the square of the range (1.5 still cost 16% on the low row,
# through the poles it dropped). std_ratio 6, not the study's 2: a pole 10-20 m out is a single
# column of returns, its neighbours far apart; at 2 the step dropped over half of those poles and a
# quarter of the ground seen through the vegetation at 5-10 m (the serpentine without GNSS: +36%
# against none, the outlier step alone +254%); a stray return stands far beyond both.
filters:
  - name: voxel
    size: 0.1
  - name: statistical_outlier
    neighbors: 20
    std_ratio: 6.0
    reference_range: 10.0
    range_exponent: 2.0
