"""References to evaluate against: trajectory files, or the GNSS topic of a bag.

GNSS fixes go to a local ENU frame with pymap3d around an origin (the first accepted fix that
agrees with the others, or one given). Every fix keeps its quality; only those of the accepted
qualities that pass the mapper's gate (`slam.gnss.gate`: no impossible coordinates, no position the
vehicle cannot have reached) become reference epochs, the others are counted by reason and kept for
the outage analysis, where a fix the gate rejects is no good fix.
"""

from __future__ import annotations

from collections import Counter
from dataclasses import dataclass, field, replace
from pathlib import Path
from typing import Literal

import numpy as np
import pymap3d

from slam.config import GnssConfig, SlamConfig
from slam.config.input import InputConfig
from slam.errors import SlamError
from slam.geometry.trajectory import QUALITIES, Trajectory
from slam.gnss.fixes import judge_fixes
from slam.io.kitti import find_kitti_root
from slam.io.open_source import open_source
from slam.io.records import STATUS_FIX, STATUS_GBAS_FIX, GnssFix
from slam.io.trajectory_files import read_trajectory


@dataclass
class GnssReferenceConfig:
    topic: str | None = None
    origin: tuple[float, float, float] | None = None  # lat, lon, alt; None: from the fixes
    qualities: tuple[str, ...] = ("rtk_fixed",)
    fixed_std: float = 0.05  # m: a GBAS fix with a larger horizontal std is RTK float
    lever_arm: tuple[float, float, float] = (0.0, 0.0, 0.0)  # antenna in the estimate's body frame
    gate: GnssConfig = field(default_factory=GnssConfig)  # the mapper's gate: speed, slack, stds
    stamp_source: Literal["header", "record"] = "header"  # as the mapper's input.stamp_source

    def as_run(self, config: SlamConfig, max_speed: float | None = None) -> GnssReferenceConfig:
        """The bag's GNSS read as the run made with `config` read it: its stamps (so that they
        are on the clock of its trajectory and gnss_used.csv), its topic unless one is given, and
        its gate (its gnss.max_speed unless `max_speed` is given)."""
        gate = config.gnss.model_copy(update={} if max_speed is None else {"max_speed": max_speed})
        topic = self.topic or config.input.gnss_topic
        return replace(self, topic=topic, gate=gate, stamp_source=config.input.stamp_source)


@dataclass
class GnssEpochs:
    """Every fix of the bag, with its quality: what the outage analysis needs."""

    stamps: np.ndarray
    quality: np.ndarray  # index into QUALITIES
    origin: tuple[float, float, float] | None = None
    counts: dict[str, int] = field(default_factory=dict)  # by quality, then the gate's rejections


def fix_quality(fix: GnssFix, fixed_std: float) -> str:
    if not fix.has_position:
        return "no_fix"
    if fix.status == STATUS_GBAS_FIX:
        return "rtk_fixed" if fix.horizontal_std <= fixed_std else "rtk_float"
    return "single" if fix.status >= STATUS_FIX else "no_fix"


def gnss_reference(bag: list[Path], config: GnssReferenceConfig) -> tuple[Trajectory, GnssEpochs]:
    """The accepted fixes as a reference trajectory (ENU), and all fixes with their quality."""
    fixes: list[GnssFix] = []
    opening = InputConfig(gnss_topic=config.topic, stamp_source=config.stamp_source)
    with open_source(bag, opening) as source:
        topic = source.resolve_topic("gnss")
        fixes = [r for r in source.records(["gnss"]) if isinstance(r, GnssFix)]
    if not fixes:
        raise SlamError(f"{bag[0]}: topic '{topic}' has no fixes")
    unknown = set(config.qualities) - set(QUALITIES)
    if unknown:
        raise SlamError(
            f"unknown GNSS quality {sorted(unknown)[0]!r} (choose from {', '.join(QUALITIES[1:])})"
        )
    quality = np.array([QUALITIES.index(fix_quality(f, config.fixed_std)) for f in fixes])
    stamps = np.array([f.stamp for f in fixes])
    counts = {q: int(np.sum(quality == QUALITIES.index(q))) for q in QUALITIES[1:]}
    accepted = np.flatnonzero(np.isin(quality, [QUALITIES.index(q) for q in config.qualities]))
    if not accepted.size:
        raise SlamError(
            f"{bag[0]}: no fix of quality {', '.join(config.qualities)} on '{topic}' ({counts})"
        )
    lla = np.array([[f.latitude, f.longitude, f.altitude] for f in fixes])
    gate = judge_fixes(fixes, stamps, lla, accepted, config.gate)
    rejected = Counter(why for why in gate.reasons if why is not None)
    counts |= dict(sorted(rejected.items()))
    if gate.origin is None:
        raise SlamError(
            f"{bag[0]}: no fix of quality {', '.join(config.qualities)} on '{topic}' passes the "
            f"GNSS gate ({', '.join(f'{why} {n}' for why, n in sorted(rejected.items()))})"
        )
    gated = np.array([why is not None for why in gate.reasons])
    quality[accepted[gated]] = QUALITIES.index("no_fix")
    used = accepted[~gated]
    origin = config.origin or tuple(lla[accepted[gate.origin]])
    e, n, u = pymap3d.geodetic2enu(lla[used, 0], lla[used, 1], lla[used, 2], *origin)
    ref = Trajectory(stamps[used], np.c_[e, n, u], None, quality[used], f"GNSS {topic}")
    ref.excluded = {q: c for q, c in counts.items() if q not in config.qualities and c}
    return ref, GnssEpochs(stamps, quality, tuple(float(v) for v in origin), counts)


def is_bag(path: Path) -> bool:
    """True for a bag (its GNSS is the reference), False for a trajectory file or KITTI folder."""
    path = Path(path)
    bag = path.is_dir() or path.suffix in (".bag", ".mcap", ".db3")
    return bag and not (path.is_dir() and find_kitti_root(path))


def load_reference(
    paths: list[Path], gnss: GnssReferenceConfig
) -> tuple[Trajectory, GnssEpochs | None]:
    """A TUM/KITTI file, or a bag (its GNSS topic)."""
    path = Path(paths[0])
    if not path.exists():
        raise SlamError(f"{path}: no such file or directory")
    if is_bag(path):
        return gnss_reference([Path(p) for p in paths], gnss)
    return read_trajectory(path), None
