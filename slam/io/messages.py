"""Build standard ROS messages (Header, Imu, NavSatFix, TFMessage) for a ROS1 or ROS2 typestore."""

from __future__ import annotations

from typing import Any

import numpy as np

from slam.io.records import GnssFix, ImuSample
from slam.io.stamps import make_time
from slam.io.tf_tree import FrameTransform


def make_header(typestore: Any, stamp: float, frame_id: str, seq: int = 0) -> Any:
    header = typestore.types["std_msgs/msg/Header"]
    fields = header.__dataclass_fields__
    kwargs: dict[str, Any] = {"stamp": make_time(typestore, stamp), "frame_id": frame_id}
    if "seq" in fields:  # ROS1 headers carry a sequence number
        kwargs["seq"] = seq
    return header(**kwargs)


def _vector3(typestore: Any, v: np.ndarray) -> Any:
    return typestore.types["geometry_msgs/msg/Vector3"](x=float(v[0]), y=float(v[1]), z=float(v[2]))


def imu_message(typestore: Any, sample: ImuSample, seq: int = 0) -> Any:
    """A `sensor_msgs/Imu`; without orientation its covariance is flagged -1, as REP 145 says."""
    q = sample.orientation if sample.orientation is not None else np.array([0.0, 0.0, 0.0, 1.0])
    orientation_cov = sample.orientation_covariance.reshape(-1).astype(np.float64)
    if sample.orientation is None:
        orientation_cov = np.zeros(9)
        orientation_cov[0] = -1.0
    return typestore.types["sensor_msgs/msg/Imu"](
        header=make_header(typestore, sample.stamp, sample.frame_id, seq),
        orientation=typestore.types["geometry_msgs/msg/Quaternion"](
            x=float(q[0]), y=float(q[1]), z=float(q[2]), w=float(q[3])
        ),
        orientation_covariance=orientation_cov,
        angular_velocity=_vector3(typestore, sample.angular_velocity),
        angular_velocity_covariance=sample.angular_velocity_covariance.reshape(-1).astype(
            np.float64
        ),
        linear_acceleration=_vector3(typestore, sample.linear_acceleration),
        linear_acceleration_covariance=sample.linear_acceleration_covariance.reshape(-1).astype(
            np.float64
        ),
    )


def navsatfix_message(typestore: Any, fix: GnssFix, seq: int = 0) -> Any:
    return typestore.types["sensor_msgs/msg/NavSatFix"](
        header=make_header(typestore, fix.stamp, fix.frame_id, seq),
        status=typestore.types["sensor_msgs/msg/NavSatStatus"](
            status=int(fix.status), service=int(fix.service)
        ),
        latitude=float(fix.latitude),
        longitude=float(fix.longitude),
        altitude=float(fix.altitude),
        position_covariance=fix.covariance.reshape(-1).astype(np.float64),
        position_covariance_type=int(fix.covariance_type),
    )


def laserscan_message(
    typestore: Any,
    stamp: float,
    frame_id: str,
    angle_min: float,
    angle_increment: float,
    ranges: np.ndarray,
    range_min: float,
    range_max: float,
    time_increment: float = 0.0,
    scan_time: float = 0.0,
    seq: int = 0,
) -> Any:
    """A `sensor_msgs/LaserScan`; ray i at `angle_min + i * angle_increment`."""
    ranges = np.asarray(ranges, dtype=np.float32)
    return typestore.types["sensor_msgs/msg/LaserScan"](
        header=make_header(typestore, stamp, frame_id, seq),
        angle_min=float(angle_min),
        angle_max=float(angle_min + (ranges.size - 1) * angle_increment),
        angle_increment=float(angle_increment),
        time_increment=float(time_increment),
        scan_time=float(scan_time),
        range_min=float(range_min),
        range_max=float(range_max),
        ranges=ranges,
        intensities=np.zeros(0, dtype=np.float32),
    )


def odometry_message(
    typestore: Any,
    stamp: float,
    pose: np.ndarray,
    frame_id: str = "odom",
    child_frame_id: str = "base_link",
    seq: int = 0,
) -> Any:
    """A planar `nav_msgs/Odometry` at (x, y, yaw), twist left zero."""
    t = typestore.types
    x, y, yaw = (float(v) for v in pose)
    pose_msg = t["geometry_msgs/msg/Pose"](
        position=t["geometry_msgs/msg/Point"](x=x, y=y, z=0.0),
        orientation=t["geometry_msgs/msg/Quaternion"](
            x=0.0, y=0.0, z=float(np.sin(yaw / 2)), w=float(np.cos(yaw / 2))
        ),
    )
    zero = t["geometry_msgs/msg/Vector3"](x=0.0, y=0.0, z=0.0)
    return t["nav_msgs/msg/Odometry"](
        header=make_header(typestore, stamp, frame_id, seq),
        child_frame_id=child_frame_id,
        pose=t["geometry_msgs/msg/PoseWithCovariance"](pose=pose_msg, covariance=np.zeros(36)),
        twist=t["geometry_msgs/msg/TwistWithCovariance"](
            twist=t["geometry_msgs/msg/Twist"](linear=zero, angular=zero), covariance=np.zeros(36)
        ),
    )


def tf_message(typestore: Any, stamp: float, transforms: list[FrameTransform]) -> Any:
    """A `tf2_msgs/TFMessage` holding one `geometry_msgs/TransformStamped` per transform."""
    t = typestore.types

    def stamped(f: FrameTransform) -> Any:
        x, y, z, w = (float(v) for v in f.rotation)
        return t["geometry_msgs/msg/TransformStamped"](
            header=make_header(typestore, stamp, f.parent),
            child_frame_id=f.child,
            transform=t["geometry_msgs/msg/Transform"](
                translation=_vector3(typestore, np.asarray(f.translation)),
                rotation=t["geometry_msgs/msg/Quaternion"](x=x, y=y, z=z, w=w),
            ),
        )

    return t["tf2_msgs/msg/TFMessage"](transforms=[stamped(f) for f in transforms])
