"""GNSS in the graph: which fixes are believed (gate, quality), their factor, and imposed outages."""
