"""2D mapping after the seed studies: LaserScan + odometry maps, RANSAC room walls, layered scans.

Pure numerics here (rays to points, lines, circles, grids); bag and CSV reading in `laser_input`,
figures in `plots`, the commands in `slam.cli`.
"""
