"""The loop search: every candidate pair verified against its target submap and neighbours, the
accepted closures and the rejections kept for run.json."""

from __future__ import annotations

import os
from collections import Counter
from collections.abc import Callable, Sequence
from concurrent.futures import ThreadPoolExecutor, as_completed
from dataclasses import dataclass, field

import numpy as np
from scipy.spatial.transform import Rotation

from slam.config.loops import LoopAdvanced
from slam.config.odometry import OdometryAdvanced
from slam.graph.submaps import Submap
from slam.loops.candidates import candidate_pairs
from slam.loops.closure import LoopClosure, LoopRejection
from slam.loops.place_recognition import PlaceMatch
from slam.loops.target_pieces import TargetPieces
from slam.loops.verification import LoopTarget, verify


@dataclass
class LoopSearch:
    candidates: int
    accepted: list[LoopClosure] = field(default_factory=list)
    rejected: list[LoopRejection] = field(default_factory=list)
    place_pairs: set[tuple[int, int]] | None = None  # pairs MapClosures proposed; None: not asked
    skipped: int = 0  # candidates not verified: a nearer target had closed their query

    def summary(self) -> dict:
        """JSON-ready counts and the accepted closures, for run reports."""
        place = None
        if self.place_pairs is not None:
            place = {
                "proposed": len(self.place_pairs),
                "accepted": sum((c.i, c.j) in self.place_pairs for c in self.accepted),
            }
        return {
            "candidates": self.candidates,
            "skipped": self.skipped,
            "place_recognition": place,
            "accepted": len(self.accepted),
            "rejected": len(self.rejected),
            "rejected_by_reason": dict(Counter(r.reason for r in self.rejected)),
            "closures": [
                {
                    "i": c.i,
                    "j": c.j,
                    "fitness": round(c.fitness, 4),
                    "shift": round(c.shift, 4),
                    "mahalanobis": round(c.mahalanobis, 3),
                    "relative_tum": _tum(c.relative),
                }
                for c in self.accepted
            ],
            "rejections": [
                {
                    "i": r.i,
                    "j": r.j,
                    "reason": r.reason,
                    **{
                        k: _number(getattr(r, k))
                        for k in ("fitness", "shift", "mahalanobis", "residual")
                    },
                }
                for r in self.rejected
            ],
        }


def _tum(pose: np.ndarray) -> list[float]:
    """x y z qx qy qz qw, the order of a TUM line."""
    quat = Rotation.from_matrix(pose[:3, :3]).as_quat()
    return [round(float(v), 6) for v in (*pose[:3, 3], *quat)]


def _number(value: float) -> float | None:
    """Rounded for a report; None where it was not computed (NaN is not JSON)."""
    return None if np.isnan(value) else round(float(value), 4)


def search_loops(
    submaps: list[Submap],
    poses: np.ndarray,
    travelled: np.ndarray,
    stamps: np.ndarray,
    relative_covariance: Callable[[int, int], np.ndarray],
    config: LoopAdvanced,
    odometry: OdometryAdvanced,
    progress: Callable[[int, int], None] | None = None,
    place: Sequence[PlaceMatch] | None = None,
) -> LoopSearch:
    """Candidates, then each verified against submap i and its neighbours, placed in i's frame
    through `poses` (the target then spans the query's extent even where i's does not); a
    neighbour too close to j in time or travel is left out, lest j match its own pass.
    `place` (MapClosures' matches) adds its pairs wherever the estimate puts them, and its
    relative poses as starts. A query's targets are tried nearest first, and with
    `until_closed` its farther ones are skipped once one closed it: the next target shares two
    of its three submaps. Pairs with the same target share one prepared target; targets are
    verified on `odometry.threads` threads (0: every core), the results kept in pair order."""
    pairs = candidate_pairs(submaps, poses, travelled, stamps, relative_covariance, config)
    index = {s.anchor: k for k, s in enumerate(submaps)}

    def apart(a: int, b: int) -> bool:
        """Anchors a and b far enough apart in time and travel to be different passes."""
        return (
            abs(stamps[a] - stamps[b]) >= config.min_time_gap
            and abs(travelled[a] - travelled[b]) >= config.min_distance_gap
        )

    starts: dict[tuple[int, int], list[np.ndarray]] = {}
    for match in place or ():
        if apart(match.i, match.j):
            starts.setdefault((match.i, match.j), []).append(match.relative)
    known = {(i, j) for i, j, _ in pairs}
    for i, j in sorted(starts.keys() - known):
        covariance = config.uncertainty_scale**2 * np.asarray(relative_covariance(i, j))
        pairs.append((i, j, covariance))
    search = LoopSearch(candidates=len(pairs), place_pairs=None if place is None else set(starts))

    def target_of(i: int, j: int) -> tuple[int, ...]:
        """i, then the anchors of submap i and of those neighbours that are another pass than j."""
        k = index[i]
        near = submaps[max(k - 1, 0) : k + 2]
        return (i, *(s.anchor for s in near if s.anchor == i or apart(s.anchor, j)))

    rank: list[int] = []  # each pair's place among its query's, nearest target first
    tried: Counter[int] = Counter()
    for _, j, _ in pairs:
        rank.append(tried[j])
        tried[j] += 1
    pieces = TargetPieces(submaps, config)

    def verify_group(target_key: tuple[int, ...], members: list[int]) -> list:
        """Every pair of the group against one target prepared for them all, in i's frame."""
        frame, anchors = poses[target_key[0]], target_key[1:]
        placed = {a: np.linalg.solve(frame, poses[a]) for a in anchors}
        raw = np.concatenate([submaps[index[a]].in_frame(p) for a, p in placed.items()])
        moved = [pieces[a].moved(p) for a, p in placed.items()]
        points = np.concatenate([m[0] for m in moved])
        normals = np.concatenate([m[1] for m in moved])
        target = LoopTarget(raw, points, normals, config, odometry)
        results = []
        for n in members:
            i, j, covariance = pairs[n]
            estimate = np.linalg.solve(frame, poses[j])
            results.append(
                verify(
                    target,
                    submaps[index[j]].points,
                    estimate,
                    covariance,
                    config,
                    odometry,
                    i,
                    j,
                    starts.get((i, j), ()),
                )  # fmt: skip
            )
        return results

    results: list = [None] * len(pairs)
    closed: set[int] = set()  # queries a nearer target has closed
    done = 0
    workers = min(len(pairs), odometry.threads or os.cpu_count() or 1) or 1
    with ThreadPoolExecutor(workers, thread_name_prefix="loops") as pool:
        # the nearest targets, then the next ones where they may be skipped; else all at once
        rounds = sorted(set(rank)) if config.until_closed else [None]
        for r in rounds:
            groups: dict[tuple[int, ...], list[int]] = {}  # target: its pairs of this round
            for n, (i, j, _) in enumerate(pairs):
                if r is not None and rank[n] != r:
                    continue
                if j in closed:
                    search.skipped += 1
                    done += 1
                    continue
                groups.setdefault(target_of(i, j), []).append(n)
            in_order = sorted(groups.items())  # by submap: a piece's uses come together
            running = {pool.submit(verify_group, *group): group[1] for group in in_order}
            for future in as_completed(running):
                for n, result in zip(running[future], future.result(), strict=True):
                    results[n] = result
                    if isinstance(result, LoopClosure):
                        closed.add(result.j)
                done += len(running[future])
                if progress is not None:
                    progress(done, len(pairs))
    if progress is not None and search.skipped:  # the skipped ones of the last round too
        progress(done, len(pairs))
    for result in results:
        if isinstance(result, LoopClosure):
            search.accepted.append(result)
        elif result is not None:
            search.rejected.append(result)
    return search
