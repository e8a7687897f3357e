"""A 2D floor-plan simulator: LaserScan bags of rooms with their truth, for tests and docs."""
