"""Small bags made by the tests with the rosbags writers, independent of the project's own writer.

Clouds are laid out byte by byte as each driver does (field order, padding, organized rows), so that
decoding is checked against layouts the decoder did not produce.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
from rosbags.rosbag1 import Writer as Ros1Writer
from rosbags.rosbag2 import StoragePlugin
from rosbags.rosbag2 import Writer as Ros2Writer
from rosbags.typesys import Stores, get_typestore

PF_CODES = {"i1": 1, "u1": 2, "i2": 3, "u2": 4, "i4": 5, "u4": 6, "f4": 7, "f8": 8}

# name -> (numpy code, offset); point_step follows each driver's real layout.
LAYOUTS: dict[str, tuple[list[tuple[str, str, int]], int]] = {
    "ouster": (
        [
            ("x", "f4", 0),
            ("y", "f4", 4),
            ("z", "f4", 8),
            ("intensity", "f4", 16),
            ("t", "u4", 20),
            ("reflectivity", "u2", 24),
            ("ring", "u2", 26),
            ("ambient", "u2", 28),
            ("range", "u4", 32),
        ],
        48,
    ),
    "velodyne": (
        [
            ("x", "f4", 0),
            ("y", "f4", 4),
            ("z", "f4", 8),
            ("intensity", "f4", 12),
            ("ring", "u2", 16),
            ("time", "f4", 18),
        ],
        22,
    ),
    "hesai": (
        [
            ("x", "f4", 0),
            ("y", "f4", 4),
            ("z", "f4", 8),
            ("intensity", "f4", 16),
            ("timestamp", "f8", 24),
            ("ring", "u2", 32),
        ],
        48,
    ),
    "livox": (
        [
            ("x", "f4", 0),
            ("y", "f4", 4),
            ("z", "f4", 8),
            ("reflectivity", "u1", 12),
            ("tag", "u1", 13),
            ("line", "u1", 14),
            ("offset_time", "u4", 18),
        ],
        26,
    ),
}


@dataclass
class CloudTruth:
    """What a test cloud holds, in the units the decoder must return."""

    stamp: float
    xyz: np.ndarray  # all points, NaN ones included
    intensity: np.ndarray
    ring: np.ndarray
    time: np.ndarray  # seconds since the sweep start
    valid: np.ndarray = field(default_factory=lambda: np.zeros(0, bool))


def typestore(fmt: str) -> Any:
    return get_typestore(Stores.ROS1_NOETIC if fmt == "ros1" else Stores.ROS2_HUMBLE)


def to_ns(stamp: float) -> int:
    whole = int(np.floor(stamp))
    return whole * 10**9 + int(round((stamp - whole) * 1e9))


def header(ts: Any, stamp: float, frame: str) -> Any:
    ns = to_ns(stamp)
    time = ts.types["builtin_interfaces/msg/Time"](sec=ns // 10**9, nanosec=ns % 10**9)
    h = ts.types["std_msgs/msg/Header"]
    if "seq" in h.__dataclass_fields__:
        return h(seq=0, stamp=time, frame_id=frame)
    return h(stamp=time, frame_id=frame)


def make_cloud(
    ts: Any,
    driver: str,
    stamp: float,
    rng: np.random.Generator,
    width: int = 64,
    height: int = 1,
    row_pad: int = 0,
    nan_every: int = 7,
    sweep: float = 0.1,
) -> tuple[Any, CloudTruth]:
    """A PointCloud2 in a driver's layout, and the truth it encodes."""
    fields, step = LAYOUTS[driver]
    n = width * height
    xyz = rng.uniform(-20, 20, size=(n, 3)).astype(np.float32)
    xyz[::nan_every] = np.nan
    intensity = rng.uniform(0, 255, n).astype(np.float32).round()
    ring = (np.arange(n) % 64).astype(np.uint16)
    time = np.sort(rng.uniform(0, sweep, n))
    flat = np.zeros((n, step), dtype=np.uint8)

    def put(name: str, values: np.ndarray) -> None:
        code, offset = next((c, o) for f, c, o in fields if f == name)
        dt = np.dtype("<" + code)
        flat[:, offset : offset + dt.itemsize] = (
            values.astype(dt).view(np.uint8).reshape(n, dt.itemsize)
        )

    for i, axis in enumerate("xyz"):
        put(axis, xyz[:, i])
    names = [f for f, _, _ in fields]
    if "reflectivity" in names:  # what the reader prefers (Ouster: calibrated for range)
        put("reflectivity", intensity)
        if "intensity" in names:
            put("intensity", intensity * 0.5 + 1)  # signal strength: a different channel
    elif "intensity" in names:
        put("intensity", intensity)
    put("ring" if "ring" in names else "line", ring)
    if driver == "ouster":
        time = np.round(time * 1e9) * 1e-9
        put("t", np.round(time * 1e9))
    elif driver == "livox":
        time = np.round(time * 1e9) * 1e-9
        put("offset_time", np.round(time * 1e9))
    elif driver == "velodyne":
        time = time.astype(np.float32).astype(np.float64)
        put("time", time)
    elif driver == "hesai":
        put("timestamp", stamp + time)
        time = (stamp + time) - stamp
    rows = np.full((height, width * step + row_pad), 0xAB, dtype=np.uint8)  # padding is garbage
    rows[:, : width * step] = flat.reshape(height, width * step)
    point_field = ts.types["sensor_msgs/msg/PointField"]
    msg = ts.types["sensor_msgs/msg/PointCloud2"](
        header=header(ts, stamp, "lidar"),
        height=height,
        width=width,
        fields=[point_field(name=f, offset=o, datatype=PF_CODES[c], count=1) for f, c, o in fields],
        is_bigendian=False,
        point_step=step,
        row_step=width * step + row_pad,
        data=rows.reshape(-1),
        is_dense=False,
    )
    truth = CloudTruth(stamp, xyz.astype(np.float64), intensity, ring, time)
    truth.valid = np.isfinite(truth.xyz).all(axis=1)
    return msg, truth


def imu_msg(ts: Any, stamp: float, gyro: np.ndarray, acc: np.ndarray) -> Any:
    vec = ts.types["geometry_msgs/msg/Vector3"]
    cov = np.zeros(9)
    cov_unknown = cov.copy()
    cov_unknown[0] = -1
    return ts.types["sensor_msgs/msg/Imu"](
        header=header(ts, stamp, "imu"),
        orientation=ts.types["geometry_msgs/msg/Quaternion"](x=0.0, y=0.0, z=0.0, w=1.0),
        orientation_covariance=cov_unknown,
        angular_velocity=vec(x=gyro[0], y=gyro[1], z=gyro[2]),
        angular_velocity_covariance=np.eye(3).reshape(-1) * 1e-4,
        linear_acceleration=vec(x=acc[0], y=acc[1], z=acc[2]),
        linear_acceleration_covariance=np.eye(3).reshape(-1) * 1e-2,
    )


def fix_msg(
    ts: Any, stamp: float, lat: float, lon: float, alt: float, status: int, var: float
) -> Any:
    return ts.types["sensor_msgs/msg/NavSatFix"](
        header=header(ts, stamp, "gnss"),
        status=ts.types["sensor_msgs/msg/NavSatStatus"](status=status, service=1),
        latitude=lat,
        longitude=lon,
        altitude=alt,
        position_covariance=np.diag([var, var, 4 * var]).reshape(-1),
        position_covariance_type=2,
    )


class RawBag:
    """Writes messages with the plain rosbags writers and remembers what was written."""

    def __init__(self, path: Path, fmt: str) -> None:
        self.path, self.fmt, self.ts = path, fmt, typestore(fmt)
        if fmt == "ros1":
            self.writer: Any = Ros1Writer(path)
        else:
            plugin = StoragePlugin.MCAP if fmt == "ros2-mcap" else StoragePlugin.SQLITE3
            self.writer = Ros2Writer(path, version=9, storage_plugin=plugin)
        self.conns: dict[str, Any] = {}

    def __enter__(self) -> RawBag:
        self.writer.open()
        return self

    def __exit__(self, *exc: object) -> None:
        self.writer.close()

    def write(self, topic: str, msgtype: str, msg: Any, record_time: float) -> None:
        if topic not in self.conns:
            self.conns[topic] = self.writer.add_connection(topic, msgtype, typestore=self.ts)
        ser = self.ts.serialize_ros1 if self.fmt == "ros1" else self.ts.serialize_cdr
        self.writer.write(self.conns[topic], to_ns(record_time), ser(msg, msgtype))


def write_sensor_bag(
    path: Path, fmt: str, driver: str = "ouster", scans: int = 5, seed: int = 0, delay: float = 0.03
) -> dict[str, list]:
    """A bag with clouds at 10 Hz, IMU at 100 Hz and fixes at 5 Hz (one NO_FIX with NaN).

    Record times lag the header stamps by `delay`, as a real driver's do.
    """
    rng = np.random.default_rng(seed)
    t0 = 1_700_000_000.25
    truth: dict[str, list] = {"clouds": [], "imu": [], "gnss": []}
    with RawBag(path, fmt) as bag:
        events: list[tuple[float, str, str, Any]] = []
        for k in range(scans):
            msg, cloud = make_cloud(bag.ts, driver, t0 + 0.1 * k, rng)
            truth["clouds"].append(cloud)
            events.append(
                (cloud.stamp + 0.1 + delay, "/points", "sensor_msgs/msg/PointCloud2", msg)
            )
        for k in range(scans * 10):
            stamp = t0 + 0.01 * k
            gyro, acc = rng.normal(size=3), rng.normal(size=3) + [0, 0, 9.81]
            truth["imu"].append((stamp, gyro, acc))
            events.append(
                (stamp + delay, "/imu", "sensor_msgs/msg/Imu", imu_msg(bag.ts, stamp, gyro, acc))
            )
        for k in range(scans * 2):
            stamp = t0 + 0.2 * k + 0.05
            nofix = k == 1
            lat, lon, alt = (np.nan,) * 3 if nofix else (48.1 + 1e-6 * k, 11.5, 520.0)
            status = -1 if nofix else 2
            truth["gnss"].append((stamp, lat, lon, alt, status))
            events.append(
                (
                    stamp + delay,
                    "/fix",
                    "sensor_msgs/msg/NavSatFix",
                    fix_msg(bag.ts, stamp, lat, lon, alt, status, 1e-4),
                )
            )
        for record_time, topic, msgtype, msg in sorted(events, key=lambda e: e[0]):
            bag.write(topic, msgtype, msg, record_time)
    return truth


def box_scene(rng: np.random.Generator, n: int = 3000) -> np.ndarray:
    """Ground, two side walls and an end wall around the sensor: every direction constrained,
    within 2-15 m (inside the default odometry ranges)."""
    u = rng.uniform(0, 1, (n, 2))
    part = np.arange(n) % 4
    ground = np.c_[-10 + 20 * u[:, 0], -5 + 10 * u[:, 1], np.full(n, -1.5)]
    left = np.c_[-10 + 20 * u[:, 0], np.full(n, -5.0), -1.5 + 3 * u[:, 1]]
    right = np.c_[-10 + 20 * u[:, 0], np.full(n, 5.0), -1.5 + 3 * u[:, 1]]
    end = np.c_[np.full(n, 10.0), -5 + 10 * u[:, 0], -1.5 + 3 * u[:, 1]]
    return np.choose(part[:, None], [ground, left, right, end])


def scene_cloud(
    ts: Any, stamp: float, xyz: np.ndarray, time_field: tuple[str, str] | None, times: Any = None
) -> Any:
    """An unorganized PointCloud2 of `xyz` (float32) with one per-point time field (name, numpy
    code) holding `times` exactly as given (raw driver units)."""
    fields = [("x", "f4"), ("y", "f4"), ("z", "f4")] + ([time_field] if time_field else [])
    dtype = np.dtype([(name, "<" + code) for name, code in fields])
    points = np.zeros(len(xyz), dtype=dtype)
    for i, axis in enumerate("xyz"):
        points[axis] = xyz[:, i]
    if time_field:
        points[time_field[0]] = times
    point_field = ts.types["sensor_msgs/msg/PointField"]
    return ts.types["sensor_msgs/msg/PointCloud2"](
        header=header(ts, stamp, "lidar"),
        height=1,
        width=len(xyz),
        fields=[
            point_field(name=name, offset=dtype.fields[name][1], datatype=PF_CODES[code], count=1)
            for name, code in fields
        ],
        is_bigendian=False,
        point_step=dtype.itemsize,
        row_step=dtype.itemsize * len(xyz),
        data=points.view(np.uint8).reshape(-1),
        is_dense=True,
    )
