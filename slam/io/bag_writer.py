"""Write bags in the three formats users record: ROS1, ROS2 sqlite3 and ROS2 MCAP.

The bag appears at its path only once it is complete (written under a temporary name first).
"""

from __future__ import annotations

from contextlib import ExitStack
from pathlib import Path
from typing import Any

import numpy as np
from rosbags.interfaces import (
    Qos,
    QosDurability,
    QosHistory,
    QosLiveliness,
    QosReliability,
    QosTime,
)
from rosbags.rosbag1 import Writer as Ros1Writer
from rosbags.rosbag2 import StoragePlugin
from rosbags.rosbag2 import Writer as Ros2Writer
from rosbags.typesys import Stores, get_types_from_msg, get_typestore

from slam.bag_formats import BAG_FORMATS, BagFormat
from slam.io.atomic import atomic_path
from slam.io.messages import (
    imu_message,
    laserscan_message,
    make_header,
    navsatfix_message,
    odometry_message,
    tf_message,
)
from slam.io.pointcloud2 import make_pointcloud2
from slam.io.records import GnssFix, ImuSample
from slam.io.stamps import sec_to_ns
from slam.io.tf_tree import FrameTransform

TFMESSAGE = "tf2_msgs/msg/TFMessage"
_NEVER = QosTime(sec=2147483647, nsec=4294967295)
# what a tf2 static broadcaster offers: latched, so a late subscriber still gets the mounting
TF_STATIC_QOS = Qos(
    QosHistory.KEEP_LAST,
    1,
    QosReliability.RELIABLE,
    QosDurability.TRANSIENT_LOCAL,
    _NEVER,
    _NEVER,
    QosLiveliness.AUTOMATIC,
    _NEVER,
    False,
)


def typestore_for(fmt: str) -> Any:
    """The typestore of a format; ROS1's gains tf2_msgs/TFMessage, which rosbags leaves out."""
    if fmt != "ros1":
        return get_typestore(Stores.ROS2_HUMBLE)
    store = get_typestore(Stores.ROS1_NOETIC)
    store.register(get_types_from_msg("geometry_msgs/TransformStamped[] transforms", TFMESSAGE))
    return store


def open_rosbags_writer(path: Path, fmt: str, ros2_version: int = 9) -> Any:
    """An unopened rosbags writer for a format."""
    if fmt == "ros1":
        return Ros1Writer(path)
    if fmt not in BAG_FORMATS:
        raise ValueError(f"unknown bag format {fmt!r} (choose from {', '.join(BAG_FORMATS)})")
    plugin = StoragePlugin.MCAP if fmt == "ros2-mcap" else StoragePlugin.SQLITE3
    return Ros2Writer(path, version=ros2_version, storage_plugin=plugin)


class BagWriter:
    """Typed records and messages to a new bag; use as a context manager."""

    def __init__(self, path: Path, fmt: BagFormat = "ros1") -> None:
        self.path = Path(path)
        self.format = fmt
        self.typestore = typestore_for(fmt)
        self._stack = ExitStack()
        self._writer: Any = None
        self._connections: dict[str, Any] = {}
        self._seq: dict[str, int] = {}

    def __enter__(self) -> BagWriter:
        tmp = self._stack.enter_context(atomic_path(self.path))
        self._writer = open_rosbags_writer(tmp, self.format)
        self._writer.open()
        return self

    def __exit__(self, exc_type: object, *rest: object) -> None:
        try:
            if self._writer is not None:
                self._writer.close()
        finally:
            self._stack.__exit__(exc_type, *rest)

    def _serialize(self, msg: Any, msgtype: str) -> bytes:
        if self.format == "ros1":
            return self.typestore.serialize_ros1(msg, msgtype)
        return self.typestore.serialize_cdr(msg, msgtype)

    def _next_seq(self, topic: str) -> int:
        self._seq[topic] = self._seq.get(topic, -1) + 1
        return self._seq[topic]

    def write(
        self, topic: str, msgtype: str, msg: Any, stamp: float, latched: bool = False
    ) -> None:
        """Write one message, recorded at `stamp` (float seconds); a `latched` topic is offered
        as tf2 offers /tf_static (ROS1 latching, ROS2 transient-local durability)."""
        if topic not in self._connections:
            qos: dict[str, Any] = {}
            if latched:
                qos = (
                    {"latching": 1}
                    if self.format == "ros1"
                    else {"offered_qos_profiles": [TF_STATIC_QOS]}
                )
            self._connections[topic] = self._writer.add_connection(
                topic, msgtype, typestore=self.typestore, **qos
            )
        self._writer.write(
            self._connections[topic], sec_to_ns(stamp), self._serialize(msg, msgtype)
        )

    def write_cloud(
        self,
        topic: str,
        stamp: float,
        frame_id: str,
        points: np.ndarray,
        record_time: float | None = None,
    ) -> None:
        """A PointCloud2 holding a structured array's fields, e.g. x, y, z, intensity, t, ring."""
        header = make_header(self.typestore, stamp, frame_id, self._next_seq(topic))
        msg = make_pointcloud2(self.typestore, header, points)
        self.write(
            topic, "sensor_msgs/msg/PointCloud2", msg, stamp if record_time is None else record_time
        )

    def write_imu(self, topic: str, sample: ImuSample) -> None:
        msg = imu_message(self.typestore, sample, self._next_seq(topic))
        self.write(topic, "sensor_msgs/msg/Imu", msg, sample.stamp)

    def write_gnss(self, topic: str, fix: GnssFix) -> None:
        msg = navsatfix_message(self.typestore, fix, self._next_seq(topic))
        self.write(topic, "sensor_msgs/msg/NavSatFix", msg, fix.stamp)

    def write_tf_static(self, stamp: float, transforms: list[FrameTransform]) -> None:
        """The fixed transforms between the sensors' frames, once, on /tf_static."""
        msg = tf_message(self.typestore, stamp, transforms)
        self.write("/tf_static", TFMESSAGE, msg, stamp, latched=True)

    def write_laserscan(self, topic: str, stamp: float, frame_id: str, **fields: Any) -> None:
        """A LaserScan; `fields` are `laserscan_message`'s (angle_min, ranges, ...)."""
        msg = laserscan_message(
            self.typestore, stamp, frame_id, seq=self._next_seq(topic), **fields
        )
        self.write(topic, "sensor_msgs/msg/LaserScan", msg, stamp)

    def write_odometry(self, topic: str, stamp: float, pose: np.ndarray) -> None:
        """A planar Odometry at (x, y, yaw), odom to base_link."""
        msg = odometry_message(self.typestore, stamp, pose, seq=self._next_seq(topic))
        self.write(topic, "nav_msgs/msg/Odometry", msg, stamp)
