"""Pre-filters: small pure functions of a point cloud, chained from config (issue 5)."""
