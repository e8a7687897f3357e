"""Which submap pairs may close a loop: apart in time and in distance travelled, and near enough
by the current estimate and its uncertainty."""

from __future__ import annotations

from collections.abc import Callable

import numpy as np

from slam.config.loops import LoopAdvanced
from slam.graph.submaps import Submap


def translation_sigma(covariance: np.ndarray) -> float:
    """Largest standard deviation of the relative translation (rotation-invariant)."""
    return float(np.sqrt(max(np.linalg.eigvalsh(covariance[3:, 3:]).max(), 0.0)))


def candidate_pairs(
    submaps: list[Submap],
    poses: np.ndarray,
    travelled: np.ndarray,
    stamps: np.ndarray,
    relative_covariance: Callable[[int, int], np.ndarray],
    config: LoopAdvanced,
) -> list[tuple[int, int, np.ndarray]]:
    """Candidate (i, j, covariance); the covariance is asked only for pairs past both gaps."""
    out = []
    for query in submaps:
        j = query.anchor
        near = []
        for target in submaps:
            i = target.anchor
            if stamps[j] - stamps[i] < config.min_time_gap:
                continue
            if travelled[j] - travelled[i] < config.min_distance_gap:
                continue
            distance = float(np.linalg.norm(poses[j][:2, 3] - poses[i][:2, 3]))
            covariance = config.uncertainty_scale**2 * np.asarray(
                relative_covariance(i, j), dtype=np.float64
            )
            if distance <= config.search_radius + config.gate * translation_sigma(covariance):
                near.append((distance, i, covariance))
        near.sort(key=lambda item: item[0])
        out.extend((i, j, cov) for _, i, cov in near[: config.max_candidates])
    return out
