"""What a `slam run` folder tells its evaluation: the ENU origin its map is local to (map.json), so
that a GNSS reference is put in the run's own frame, the fixes the run used (run.json,
gnss_used.csv), so that outages are the run's (its dropouts, its gate), not the bag's, and its
effective config (config.yaml), so that a bag's GNSS is read as the run read it."""

from __future__ import annotations

import json
import warnings
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from slam.config import ConfigDeprecation, SlamConfig, load_config
from slam.errors import SlamError
from slam.outputs.gnss_used import read_gnss_used


@dataclass
class RunGnss:
    """The stamps of the fixes a run's graph used, and the dropouts it was given."""

    stamps: np.ndarray
    dropout: list[str] = field(default_factory=list)

    def describe(self) -> str:
        imposed = f", dropout {', '.join(self.dropout)}" if self.dropout else ""
        return f"the {len(self.stamps)} fixes the run used{imposed}"


@dataclass
class RunFolder:
    path: Path
    origin: tuple[float, float, float] | None  # lat, lon, alt of the map's ENU frame
    gnss: RunGnss | None  # None: the run did not record it, or the estimate is not its trajectory
    config: SlamConfig | None = None  # config.yaml: its input.stamp_source, its GNSS gate


def _json(path: Path) -> dict:
    try:
        content = json.loads(path.read_text())
    except (OSError, ValueError) as exc:
        raise SlamError(f"{path}: not readable JSON ({exc.__class__.__name__})") from exc
    if not isinstance(content, dict):
        raise SlamError(f"{path}: not a JSON object")
    return content


def _origin(map_json: Path, content: dict) -> tuple[float, float, float] | None:
    origin = content.get("origin")
    if origin is None or content.get("frame") != "enu":
        return None
    try:
        return tuple(float(origin[k]) for k in ("latitude", "longitude", "altitude"))  # type: ignore[return-value]
    except (KeyError, TypeError, ValueError) as exc:
        raise SlamError(f"{map_json}: origin is not latitude, longitude, altitude") from exc


def _gnss(folder: Path) -> RunGnss | None:
    report = folder / "run.json"
    if not report.exists():
        return None
    gnss = _json(report).get("gnss")
    if not isinstance(gnss, dict):
        return None
    dropout = [str(s) for s in gnss.get("dropout") or []]
    if not gnss.get("enabled", True) or not gnss.get("used"):
        return RunGnss(np.zeros(0), dropout)
    used = folder / str(gnss.get("used_file", ""))
    return RunGnss(read_gnss_used(used), dropout) if used.is_file() else None


def run_folder(estimate: Path) -> RunFolder | None:
    """The run an estimate comes from: a `slam run` folder, or a trajectory beside its map.json
    (the fixes used only for the trajectory map.json names); None for any other file."""
    folder = estimate if estimate.is_dir() else estimate.parent
    map_json = folder / "map.json"
    if not map_json.is_file():
        return None
    content = _json(map_json)
    own = estimate.is_dir() or estimate.name == content.get("trajectory", "trajectory_tum.txt")
    config = folder / "config.yaml"
    return RunFolder(
        folder,
        _origin(map_json, content),
        _gnss(folder) if own else None,
        _run_config(config) if config.is_file() else None,
    )


def _run_config(path: Path) -> SlamConfig:
    """The run's effective config; one written by an earlier version in the old key layout is
    read without a warning per moved key (the user did not write it)."""
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", ConfigDeprecation)
        return load_config(path)
