"""Per-point time fields of common LiDAR drivers, and their conversion to sweep-relative seconds.

Integer fields count nanoseconds, floating-point fields count seconds. Every driver's field is an
offset from the sweep start except `timestamp` (Hesai, Robosense), which is absolute.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Literal

import numpy as np

from slam.config.input import TimeFieldConfig
from slam.io.pointcloud2 import CloudField

# A "relative" field whose values exceed this many seconds is really an absolute time.
_ABSOLUTE_THRESHOLD_S = 1e5


@dataclass(frozen=True)
class TimeField:
    name: str
    scale: float
    absolute: bool
    driver: str


# Looked up in this order; the first field present wins.
KNOWN_TIME_FIELDS: tuple[tuple[str, bool, str], ...] = (
    ("t", False, "Ouster"),
    ("offset_time", False, "Livox"),
    ("time", False, "Velodyne"),
    ("timestamp", True, "Hesai/Robosense"),
)


def detect_time_field(
    fields: list[CloudField], override: TimeFieldConfig | None = None
) -> TimeField | None:
    """The per-point time field of a cloud, from the override or the known drivers' names."""
    by_name = {f.name: f for f in fields}
    if override is not None:
        if override.name not in by_name:
            return None
        return TimeField(override.name, override.scale, override.absolute, "config")
    for name, absolute, driver in KNOWN_TIME_FIELDS:
        field = by_name.get(name)
        if field is not None:
            scale = 1e-9 if field.is_integer else 1.0
            return TimeField(name, scale, absolute, driver)
    return None


def sweep_times(
    values: np.ndarray,
    spec: TimeField,
    stamp: float,
    stamp_marks: Literal["start", "end"],
) -> tuple[np.ndarray, float]:
    """Per-point seconds since the sweep start, and the absolute sweep start.

    `values` is the time field already in seconds (× `spec.scale`); `stamp` is `header.stamp`; `stamp_marks` says whether it is the first or the last instant.
    """
    if values.size == 0:
        return values, stamp
    absolute = spec.absolute or float(values.max()) > _ABSOLUTE_THRESHOLD_S
    if absolute:
        start = stamp if stamp_marks == "start" else float(values.min())
        return values - start, start
    earliest = float(values.min())
    if earliest < 0:  # offsets before the stamp (drivers that stamp the sweep end): from the stamp
        return values - earliest, stamp + earliest
    # Offsets from the sweep start: only the start instant depends on what the stamp marks.
    start = stamp if stamp_marks == "start" else stamp - float(values.max())
    return values, start
