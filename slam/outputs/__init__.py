"""Everything `slam run` writes: the map (PLY, JSON, top-down picture), trajectories, the GNSS
fixes used, the degeneracy plot, and run.json's report."""
