# Density noise removal with DBSCAN semantics (the 2D-mapping study's eps 0.3 m, 10 samples).
filters:
  - name: dbscan
    eps: 0.3
    min_samples: 10
