"""The map of a `slam run` folder, as an export reads it: map.ply and, from map.json, the frame
and the GNSS origin it is local to."""

from __future__ import annotations

import json
from dataclasses import dataclass
from pathlib import Path

from slam.errors import SlamError


@dataclass(frozen=True)
class RunMap:
    ply: Path
    frame: str
    origin: tuple[float, float, float] | None  # latitude, longitude, altitude; None: no GNSS


def run_map(folder: Path) -> RunMap:
    """The map of the run in `folder`; one line naming the file or field if it has none."""
    folder = Path(folder)
    if not folder.is_dir():
        raise SlamError(f"{folder}: not a folder (give a `slam run` output folder)")
    ply, description = folder / "map.ply", folder / "map.json"
    for path in (ply, description):
        if not path.is_file():
            raise SlamError(f"{path}: not found (a `slam run` folder has map.ply and map.json)")
    try:
        content = json.loads(description.read_text())
        frame = str(content["frame"])
        origin = content["origin"]
        lla = (
            None
            if origin is None
            else (float(origin["latitude"]), float(origin["longitude"]), float(origin["altitude"]))
        )
    except (ValueError, KeyError, TypeError) as exc:
        raise SlamError(
            f"{description}: no valid frame and origin ({exc.__class__.__name__}: {exc})"
        ) from None
    if lla is not None and not (-90 <= lla[0] <= 90 and -180 <= lla[1] <= 180):
        raise SlamError(f"{description}: origin {lla} is not a latitude and longitude")
    return RunMap(ply, frame, lla)
