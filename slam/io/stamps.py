"""ROS time stamps to and from float seconds."""

from __future__ import annotations

from typing import Any


def stamp_to_sec(stamp: Any) -> float:
    """`builtin_interfaces/Time` (or ROS1 time) to float64 seconds."""
    return int(stamp.sec) + int(stamp.nanosec) * 1e-9


def stamp_to_ns(stamp: Any) -> int:
    return int(stamp.sec) * 1_000_000_000 + int(stamp.nanosec)


def sec_to_ns(seconds: float) -> int:
    return int(round(seconds * 1e9))


def make_time(typestore: Any, seconds: float) -> Any:
    """A `builtin_interfaces/Time` of the typestore for float seconds (rounded to the ns)."""
    ns = sec_to_ns(seconds)
    return typestore.types["builtin_interfaces/msg/Time"](sec=ns // 1_000_000_000, nanosec=ns % 1_000_000_000)
