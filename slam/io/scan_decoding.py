"""PointCloud2 and LaserScan messages to `Scan` records."""

from __future__ import annotations

from typing import Any

import numpy as np

from slam.config.input import InputConfig
from slam.errors import SlamError
from slam.io.compaction import compact_valid
from slam.io.pointcloud2 import cloud_array, cloud_fields
from slam.io.records import Scan
from slam.io.stamps import stamp_to_sec
from slam.io.time_fields import detect_time_field, sweep_times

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
    if config.intensity_field is not None and config.intensity_field not in names:
        raise SlamError(
            f"{where}: configured intensity field '{config.intensity_field}' is not in the cloud "
            f"(fields: {', '.join(names)})"
        )
    intensity_name = config.intensity_field or _first_present(INTENSITY_FIELDS, names)
    ring_name = _first_present(RING_FIELDS, names)
    xyz, index, intensity, ring, time = compact_valid(
        arr["x"],
        arr["y"],
        arr["z"],
        None if intensity_name is None else arr[intensity_name],
        None if ring_name is None else arr[ring_name],
        None if spec is None else arr[spec.name],
        1.0 if spec is None else spec.scale,
    )
    stamp = stamp_to_sec(msg.header.stamp)
    if spec is not None:
        time, sweep_start = sweep_times(time, spec, stamp, config.stamp_marks)
    else:
        sweep_start = stamp if config.stamp_marks == "start" else stamp - config.sweep_period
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


def decode_laserscan(msg: Any, where: str) -> Scan:
    """A planar scan to points in its frame (z = 0); invalid ranges dropped.

    Ray i is at angle `angle_min + i * angle_increment` and time `i * time_increment` after the
    stamp (the ROS convention: the stamp is the first ray).
    """
    ranges = np.asarray(msg.ranges, dtype=np.float64)
    angles = float(msg.angle_min) + np.arange(ranges.size) * float(msg.angle_increment)
    valid = (
        np.isfinite(ranges) & (ranges >= float(msg.range_min)) & (ranges <= float(msg.range_max))
    )
    index = np.flatnonzero(valid)
    r, a = ranges[index], angles[index]
    points = np.column_stack([r * np.cos(a), r * np.sin(a), np.zeros_like(r)])
    intensities = np.asarray(msg.intensities, dtype=np.float32)
    time_increment = float(msg.time_increment)
    stamp = stamp_to_sec(msg.header.stamp)
    return Scan(
        stamp=stamp,
        points=points,
        frame_id=str(msg.header.frame_id),
        intensity=intensities[index] if intensities.size == ranges.size else None,
        time=index * time_increment if time_increment > 0 else None,
        sweep_start=stamp,
        source_index=index,
    )
