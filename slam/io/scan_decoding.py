"""PointCloud2 and LaserScan messages to `Scan` records."""

from __future__ import annotations

from dataclasses import dataclass
from itertools import pairwise
from typing import Any

import numpy as np

from slam.config.input import InputConfig
from slam.errors import SlamError
from slam.io.compaction import compact_valid
from slam.io.laser_angles import check_laser_angles
from slam.io.pointcloud2 import cloud_array, cloud_fields
from slam.io.records import Scan
from slam.io.stamps import stamp_to_sec
from slam.io.time_fields import detect_time_field, sweep_times, time_unit

# Ouster's `reflectivity` is calibrated for range; its `intensity` is signal strength, bright near
# the sensor and dark far away, so reflectivity comes first where a cloud has both.
INTENSITY_FIELDS = ("reflectivity", "intensity", "reflectance", "i")
RING_FIELDS = ("ring", "line", "laser_id", "channel")


def _first_present(names: tuple[str, ...], available: tuple[str, ...]) -> str | None:
    return next((n for n in names if n in available), None)


def decode_pointcloud2(msg: Any, config: InputConfig, where: str) -> Scan:
    """Decode any PointCloud2 layout; NaN/inf points and Ouster's (0, 0, 0) no-returns are dropped.

    `Scan.source_index` keeps each surviving point's index in the original cloud, so that a filter's
    mask can be mapped back onto the message.
    """
    arr = cloud_array(msg, where)
    names = arr.dtype.names or ()
    missing = [axis for axis in ("x", "y", "z") if axis not in names]
    if missing:
        raise SlamError(f"{where}: cloud has no '{missing[0]}' field (fields: {', '.join(names)})")
    spec = detect_time_field(cloud_fields(msg), config.time_field)
    if config.time_field is not None and spec is None:
        raise SlamError(
            f"{where}: configured time field '{config.time_field.name}' is not in the cloud"
        )
    configured = config.advanced.intensity_field
    if configured is not None and configured not in names:
        raise SlamError(
            f"{where}: configured intensity field '{configured}' is not in the cloud "
            f"(fields: {', '.join(names)})"
        )
    intensity_name = configured or _first_present(INTENSITY_FIELDS, names)
    ring_name = _first_present(RING_FIELDS, names)
    used = ["x", "y", "z", intensity_name, ring_name, None if spec is None else spec.name]
    _check_used_fields(arr.dtype, [name for name in used if name is not None], where)
    xyz, index, intensity, ring, time = compact_valid(
        arr["x"],
        arr["y"],
        arr["z"],
        None if intensity_name is None else arr[intensity_name],
        None if ring_name is None else arr[ring_name],
        None if spec is None else arr[spec.name],
    )
    stamp = stamp_to_sec(msg.header.stamp)
    if spec is not None:
        unit = time_unit(time, spec, stamp, config.advanced.sweep_period, where)
        time, sweep_start = sweep_times(time, unit, stamp, config.stamp_marks)
    else:
        sweep_start = (
            stamp if config.stamp_marks == "start" else stamp - config.advanced.sweep_period
        )
    return Scan(
        stamp=stamp,
        points=xyz,
        frame_id=str(msg.header.frame_id),
        intensity=intensity,
        ring=ring,
        time=time,
        sweep_start=sweep_start,
        source_index=index,
    )


def _check_used_fields(dtype: np.dtype, names: list[str], where: str) -> None:
    """Refuse used fields that cannot each hold one number per point: a PointField count above 1
    (a 2-D column would reach the compaction), or fields sharing bytes (x declared float64 spans
    y: both garbage, silently)."""
    spans = []
    for name in dict.fromkeys(names):
        sub, offset = dtype.fields[name][:2]
        if sub.shape:
            raise SlamError(
                f"{where}: field '{name}' has count {int(np.prod(sub.shape))}: one value per point "
                "expected"
            )
        spans.append((offset, offset + sub.itemsize, name))
    spans.sort()
    for (_, end, first), (start, _, second) in pairwise(spans):
        if start < end:
            raise SlamError(f"{where}: fields '{first}' and '{second}' overlap in each point")


@dataclass
class LaserRays:
    """A LaserScan's valid returns: ray i at `angles[i]`, `offsets[i]` seconds after the stamp
    (the ROS convention: the stamp is the first ray). `index` is each ray's place in the message;
    `dropped` counts the invalid ranges by reason."""

    stamp: float
    frame_id: str
    angles: np.ndarray
    ranges: np.ndarray
    offsets: np.ndarray
    index: np.ndarray
    dropped: dict[str, int]

    def points(self) -> np.ndarray:
        """(N, 2) in the scanner's frame."""
        return np.column_stack(
            [self.ranges * np.cos(self.angles), self.ranges * np.sin(self.angles)]
        )


def laser_rays(msg: Any, where: str) -> LaserRays:
    """The valid rays of a `sensor_msgs/LaserScan`: finite and within [range_min, range_max]
    (and above zero: the (0, 0) no-returns some drivers write)."""
    check_laser_angles(msg, where)
    ranges = np.asarray(msg.ranges, dtype=np.float64)
    rmin, rmax = float(msg.range_min), float(msg.range_max)
    finite = np.isfinite(ranges)
    reasons = {
        "nan": np.isnan(ranges),
        "inf": np.isinf(ranges),
        "below_range_min": finite & ((ranges < rmin) | (ranges <= 0)),
        "above_range_max": finite & (ranges > rmax),
    }
    valid = ~np.logical_or.reduce(list(reasons.values()))
    index = np.flatnonzero(valid)
    time_increment = float(msg.time_increment)
    return LaserRays(
        stamp=stamp_to_sec(msg.header.stamp),
        frame_id=str(msg.header.frame_id),
        angles=float(msg.angle_min) + index * float(msg.angle_increment),
        ranges=ranges[index],
        offsets=index * time_increment if time_increment > 0 else np.zeros(index.size),
        index=index,
        dropped={k: int(v.sum()) for k, v in reasons.items()},
    )


def decode_laserscan(msg: Any, where: str) -> Scan:
    """A planar scan to points in its frame (z = 0); invalid ranges dropped."""
    rays = laser_rays(msg, where)
    xy = rays.points()
    intensities = np.asarray(msg.intensities, dtype=np.float32)
    return Scan(
        stamp=rays.stamp,
        points=np.column_stack([xy, np.zeros(len(xy))]),
        frame_id=rays.frame_id,
        intensity=intensities[rays.index] if intensities.size == len(msg.ranges) else None,
        time=rays.offsets if float(msg.time_increment) > 0 else None,
        sweep_start=rays.stamp,
        source_index=rays.index,
    )
