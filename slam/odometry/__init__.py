"""Scan-matching odometry: KISS-ICP, the Gaussian-map refinement, deskew, the forward axis, degeneracy and the IMU's prediction."""
