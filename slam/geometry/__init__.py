"""Small shared maths: SO(3), voxel hashing and grids, alignment, timed trajectories."""
