"""solarslam: offline LiDAR graph-SLAM for recorded ROS bags, built for solar parks."""

__version__ = "0.1.0"
