"""ROS time stamps to and from float seconds."""

from __future__ import annotations

import math
from typing import Any


def stamp_to_sec(stamp: Any) -> float:
    """`builtin_interfaces/Time` (or ROS1 time) to float64 seconds."""
    return int(stamp.sec) + int(stamp.nanosec) * 1e-9


def sec_to_ns(seconds: float) -> int:
    """Float seconds to integer ns without the ~100 ns loss of `seconds * 1e9` at epoch scale."""
    whole = math.floor(seconds)
    return whole * 1_000_000_000 + int(round((seconds - whole) * 1e9))


def make_time(typestore: Any, seconds: float) -> Any:
    """A `builtin_interfaces/Time` of the typestore for float seconds (rounded to the ns)."""
    ns = sec_to_ns(seconds)
    return typestore.types["builtin_interfaces/msg/Time"](
        sec=ns // 1_000_000_000, nanosec=ns % 1_000_000_000
    )
