"""2D mapping as the seed studies did it: LaserScan + odometry maps, RANSAC room walls, layered
scans.

Pure numerics here (rays to points, lines, circles, grids); bag and CSV reading in `laser_input`,
figures in `plots`, result files in `outputs`, the commands in `slam.cli`, and the scenes they are
tested on in `slam.sim.planar`.
"""
