# Density noise removal with DBSCAN semantics (the 2D-mapping study's eps 0.3 m, 10 samples),
# eps grown with range for a 3D LiDAR: at least 0.08 m per metre, in doubling steps. With a
# fixed 0.3 m every return beyond ~25 m is "noise", and the far returns hold the odometry's
# rotation (2-3 degrees of drift over a row); at 0.04 m per metre a fifth of the 5 cm poles
# (a single column of returns) still went, and they hold the position along the row.
filters:
  - name: dbscan
    eps: 0.3
    min_samples: 10
    eps_per_m: 0.08
