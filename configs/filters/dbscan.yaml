# Density noise removal with DBSCAN semantics (the 2D-mapping study's eps 0.3 m, 10 samples),
# eps grown with range for a 3D LiDAR: at least 0.04 m per metre (about four beam spacings of a
# 64-beam sensor), in doubling steps. With a fixed 0.3 m, every return beyond ~25 m is "noise",
# and those far returns are what holds the odometry's rotation (2-3 degrees of drift on a row).
filters:
  - name: dbscan
    eps: 0.3
    min_samples: 10
    eps_per_m: 0.04
