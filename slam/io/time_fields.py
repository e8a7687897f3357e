"""Per-point time fields of common LiDAR drivers, and their conversion to sweep-relative seconds.

A field's name says which driver wrote it and whether it usually holds an offset from the sweep
start or an absolute time (`timestamp`: Hesai, Robosense); its unit and origin are decided from
its values, since drivers disagree (nanoseconds in uint32 or float64, microseconds, seconds):
one sweep's times span about one sweep period (`input.advanced.sweep_period`), offsets start near
zero and absolute times lie near `header.stamp`. Exactly one unit fits, the units being a thousand
apart; a wrong guess stamped a trajectory at 1.7e18 s or shrank a sweep to 0.1 ms.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Literal

import numpy as np

from slam.config.input import TimeFieldConfig
from slam.errors import SlamError
from slam.io.pointcloud2 import CloudField

UNITS: tuple[tuple[str, float], ...] = (("s", 1.0), ("ms", 1e-3), ("us", 1e-6), ("ns", 1e-9))
# A sweep's times span at most FIT sweep periods (a full one: at least 1/FIT of a period), and
# start within FIT periods of zero (an offset) or of the stamp (an absolute time).
FIT = 5.0


class TimeFieldError(SlamError):
    """A sweep's per-point times fit no unit. Refused on the first scan of a topic; a later
    scan that does not fit (one garbled sweep in an hour) is skipped and counted instead."""


@dataclass(frozen=True)
class TimeField:
    """Which field holds per-point time; `scale` (seconds per unit) and `absolute` are given by
    the config, else `scale` is None and `absolute` is the driver's usual origin."""

    name: str
    scale: float | None
    absolute: bool
    driver: str
    is_integer: bool = False


@dataclass(frozen=True)
class TimeUnit:
    """Seconds per unit of a time field, and whether it is absolute or an offset."""

    scale: float
    absolute: bool

    @property
    def label(self) -> str:
        return next((name for name, s in UNITS if s == self.scale), f"{self.scale:g} s")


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
        field = by_name.get(override.name)
        if field is None:
            return None
        return TimeField(field.name, override.scale, override.absolute, "config", field.is_integer)
    for name, absolute, driver in KNOWN_TIME_FIELDS:
        field = by_name.get(name)
        if field is not None:
            return TimeField(name, None, absolute, driver, field.is_integer)
    return None


def _fits(low: float, high: float, unit: TimeUnit, stamp: float, period: float) -> bool:
    """Whether values in [low, high] read in `unit` could be one sweep's times."""
    origin = stamp if unit.absolute else 0.0
    starts_near = abs(low * unit.scale - origin) <= FIT * period
    return starts_near and (high - low) * unit.scale <= FIT * period


def time_unit(
    values: np.ndarray, spec: TimeField, stamp: float, period: float, where: str
) -> TimeUnit:
    """The unit and origin of a sweep's raw time values: the config's, checked, else the one
    that fits (a full sweep's span preferred, then the driver's origin, then nanoseconds for
    integers and seconds for floats). Values that fit nothing are an error naming
    `input.time_field`, the setting that says what they are."""
    if values.size == 0:
        return TimeUnit(spec.scale or 1.0, spec.absolute)
    bad = int(np.count_nonzero(~np.isfinite(values)))
    if bad:  # no unit makes them times, and their span would read as NaN
        raise TimeFieldError(
            f"{where}: per-point time field '{spec.name}' holds NaN or inf in {bad} of "
            f"{values.size} points; name another field with input.time_field"
        )
    low, high = float(values.min()), float(values.max())
    if spec.scale is not None:
        unit = TimeUnit(spec.scale, spec.absolute)
        if not _fits(low, high, unit, stamp, period):
            raise TimeFieldError(
                f"{where}: input.time_field '{spec.name}' read with scale {spec.scale:g}"
                f"{' as absolute time' if spec.absolute else ' as offsets'} gives "
                f"{_described(low, high, unit, stamp)}, not one sweep of about "
                f"input.advanced.sweep_period {period:g} s"
            )
        return unit
    default = 1e-9 if spec.is_integer else 1.0

    def preference(unit: TimeUnit) -> tuple[bool, bool, bool]:
        full = (high - low) * unit.scale >= period / FIT
        return full, unit.absolute == spec.absolute, unit.scale == default

    candidates = [
        TimeUnit(scale, absolute)
        for absolute in (False, True)
        for _, scale in UNITS
        if _fits(low, high, TimeUnit(scale, absolute), stamp, period)
    ]
    if not candidates:
        raise TimeFieldError(
            f"{where}: per-point time field '{spec.name}' fits no unit (s, ms, us, ns) as one "
            f"sweep of about input.advanced.sweep_period {period:g} s: its values run from "
            f"{low:.6g} to {high:.6g} (span {high - low:.6g}) with header.stamp at {stamp:.3f} s; say what "
            f"they are with input.time_field (name, scale, absolute)"
        )
    return max(candidates, key=preference)


def _described(low: float, high: float, unit: TimeUnit, stamp: float) -> str:
    start = low * unit.scale - (stamp if unit.absolute else 0.0)
    return f"a span of {(high - low) * unit.scale:.6g} s starting {start:.6g} s from the stamp"


def sweep_times(
    values: np.ndarray,
    unit: TimeUnit,
    stamp: float,
    stamp_marks: Literal["start", "end"],
) -> tuple[np.ndarray, float]:
    """Per-point seconds since the sweep start, and the absolute sweep start.

    `values` are the field's raw values (float64); `stamp` is `header.stamp`; `stamp_marks` says
    whether it is the first or the last instant. Absolute times are taken from their earliest
    value before scaling, so that nanoseconds since the epoch keep their precision.
    """
    if values.size == 0:
        return values, stamp
    low = float(values.min())
    if unit.absolute:
        since_low = (values - low) * unit.scale
        start = stamp if stamp_marks == "start" else low * unit.scale
        return since_low + (low * unit.scale - start), start
    values = values * unit.scale
    earliest = low * unit.scale
    if earliest < 0:  # offsets before the stamp (drivers that stamp the sweep end): from the stamp
        return values - earliest, stamp + earliest
    # Offsets from the sweep start: only the start instant depends on what the stamp marks.
    start = stamp if stamp_marks == "start" else stamp - float(values.max())
    return values, start
