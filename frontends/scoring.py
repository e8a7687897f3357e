"""How well a filter chain separates classes: per class, the fraction of returns kept and removed."""

from __future__ import annotations

from collections.abc import Callable, Iterable
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from frontends.chain import FilterChain
from slam.errors import SlamError
from slam.io.records import Scan

__all__ = ["ClassScores", "score"]


@dataclass
class ClassScores:
    names: tuple[str, ...]
    total: np.ndarray = field(init=False)
    kept: np.ndarray = field(init=False)

    def __post_init__(self) -> None:
        self.total = np.zeros(len(self.names), np.int64)
        self.kept = np.zeros(len(self.names), np.int64)

    def add(self, labels: np.ndarray, keep: np.ndarray) -> None:
        n = len(self.names)
        self.total += np.bincount(labels, minlength=n)[:n]
        self.kept += np.bincount(labels[keep], minlength=n)[:n]

    def as_dict(self) -> dict[str, dict[str, float]]:
        out = {}
        for i, name in enumerate(self.names):
            if self.total[i] == 0:
                continue
            kept = self.kept[i] / self.total[i]
            out[name] = {
                "points": int(self.total[i]),
                "kept": float(kept),
                "removed": float(1 - kept),
            }
        return out


def score(
    scans: Iterable[Scan],
    labels_of: Callable[[int, Scan], np.ndarray],
    names: tuple[str, ...],
    chain: FilterChain,
    progress: Callable[[int], None] | None = None,
) -> dict[str, Any]:
    """Run the chain on every scan and count, per class, what it kept."""
    scores = ClassScores(names)
    n = 0
    for k, scan in enumerate(scans):
        labels = labels_of(k, scan)
        if labels.shape != (len(scan),):
            raise SlamError(f"scan {k}: {labels.size} labels for {len(scan)} points")
        scores.add(labels, chain(scan))
        n += 1
        if progress is not None:
            progress(n)
    return {"scans": n, "classes": scores.as_dict(), "filters": chain.report()}
