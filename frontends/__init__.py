"""Pre-filters: small classes, each a pure call on a point cloud, found by name (built in or a
plug-in), chained from config, and scored against the points' true classes."""
