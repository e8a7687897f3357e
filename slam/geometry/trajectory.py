"""A timed trajectory: positions, optional orientations and, for references, a quality per epoch."""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
from scipy.spatial.transform import Rotation

# Reference epoch qualities, best first; files and simulators give "truth".
QUALITIES = ("truth", "rtk_fixed", "rtk_float", "single", "no_fix")


@dataclass
class Trajectory:
    stamps: np.ndarray  # (N,) seconds, increasing
    positions: np.ndarray  # (N, 3)
    orientations: Rotation | None = None  # body to world, N of them
    quality: np.ndarray | None = None  # (N,) index into QUALITIES
    name: str = ""
    excluded: dict[str, int] = field(default_factory=dict)  # epochs left out, by reason

    def __post_init__(self) -> None:
        self.stamps = np.asarray(self.stamps, dtype=np.float64)
        self.positions = np.asarray(self.positions, dtype=np.float64).reshape(-1, 3)
        if self.stamps.shape[0] != self.positions.shape[0]:
            raise ValueError(
                f"{self.name}: {len(self.stamps)} stamps but {len(self.positions)} positions"
            )
        if self.stamps.size > 1 and np.any(np.diff(self.stamps) <= 0):
            order = np.argsort(self.stamps, kind="stable")
            keep = np.r_[True, np.diff(self.stamps[order]) > 0]
            self._select(order[keep])

    def _select(self, idx: np.ndarray) -> None:
        self.stamps = self.stamps[idx]
        self.positions = self.positions[idx]
        if self.orientations is not None:
            self.orientations = self.orientations[idx]
        if self.quality is not None:
            self.quality = self.quality[idx]

    def __len__(self) -> int:
        return int(self.stamps.size)

    def subset(self, idx: np.ndarray) -> Trajectory:
        return Trajectory(
            self.stamps[idx],
            self.positions[idx],
            None if self.orientations is None else self.orientations[idx],
            None if self.quality is None else self.quality[idx],
            self.name,
            dict(self.excluded),
        )

    def transformed(self, rotation: Rotation, translation: np.ndarray) -> Trajectory:
        """The trajectory moved by x -> R x + t (orientations too)."""
        return Trajectory(
            self.stamps,
            rotation.apply(self.positions) + translation,
            None if self.orientations is None else rotation * self.orientations,
            self.quality,
            self.name,
            dict(self.excluded),
        )

    def shifted(self, offset: float) -> Trajectory:
        """The same trajectory with `offset` seconds added to every stamp."""
        out = self.subset(np.arange(len(self)))
        out.stamps = self.stamps + offset
        return out

    @property
    def duration(self) -> float:
        return float(self.stamps[-1] - self.stamps[0]) if len(self) else 0.0

    @property
    def length(self) -> float:
        """Path length in metres."""
        return float(np.linalg.norm(np.diff(self.positions, axis=0), axis=1).sum())
