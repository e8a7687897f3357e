"""Trajectory evaluation against RTK and TUM references (issue 4)."""
