"""Reading and writing recorded data: bags (ROS1, ROS2 sqlite3 and MCAP), KITTI folders and
trajectory files; the checks on what a recording holds (stamps, per-point times, gaps, IMU
readings); and output folders written atomically."""

from slam.io.bag_source import BagSource
from slam.io.kitti import KittiSource
from slam.io.open_source import open_source
from slam.io.records import GnssFix, ImuSample, Record, Scan
from slam.io.source import Source, TopicInfo

__all__ = [
    "BagSource",
    "GnssFix",
    "ImuSample",
    "KittiSource",
    "Record",
    "Scan",
    "Source",
    "TopicInfo",
    "open_source",
]
