"""IMU preintegration and its velocity and bias states in the pose graph."""
