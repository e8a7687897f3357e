"""The simulator's meta.json beside a bag: the mounting and ENU origin a user would otherwise
have to type."""

from __future__ import annotations

import json
from pathlib import Path

from slam.config import SlamConfig


def simulator_meta(bag: Path) -> dict | None:
    """meta.json beside a simulated run.bag (or run/ folder), or None for any other input."""
    meta = Path(bag).parent / "meta.json"
    if not meta.is_file():
        return None
    try:
        info = json.loads(meta.read_text())
    except (OSError, json.JSONDecodeError):
        return None
    return info if isinstance(info, dict) and "origin" in info else None


def meta_origin(info: dict) -> tuple[float, float, float]:
    o = info["origin"]
    return (float(o["lat"]), float(o["lon"]), float(o["alt"]))


def apply_meta_defaults(config: SlamConfig, bag: Path) -> SlamConfig:
    """Fill the ENU origin where the config leaves it open from a simulated bag's meta.json (its
    mounting is slam.io.extrinsics' to resolve). Changes and returns `config`."""
    meta = simulator_meta(bag)
    if config.gnss.origin is None and meta is not None:
        config.gnss.origin = meta_origin(meta)
    return config
