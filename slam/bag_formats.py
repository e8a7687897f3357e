"""The bag formats users record, by name: a module of its own so that a configuration can name them
without loading the readers and writers in `slam.io`."""

from __future__ import annotations

from typing import Literal

BagFormat = Literal["ros1", "ros2-sqlite3", "ros2-mcap"]
BAG_FORMATS: tuple[str, ...] = ("ros1", "ros2-sqlite3", "ros2-mcap")
