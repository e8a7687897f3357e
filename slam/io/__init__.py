"""Reading and writing recorded data: bags (ROS1, ROS2 sqlite3 and MCAP) and KITTI folders."""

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
