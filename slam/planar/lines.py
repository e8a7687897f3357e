"""Lines in the plane: total least squares, and RANSAC with the seed studies' model choices.

A line is n·p = c with a unit normal n. RANSAC draws two-point samples in batches and stops once
the best model so far has been found with probability `confidence`:
N = log(1 - confidence) / log(1 - w²), w its inlier fraction.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Literal

import numpy as np

Selection = Literal["inliers", "extent", "rmse"]
SELECTIONS: tuple[str, ...] = ("inliers", "extent", "rmse")
BATCH = 128  # hypotheses scored together


@dataclass
class Line:
    normal: np.ndarray  # (2,) unit
    offset: float  # n·p = offset

    @property
    def direction(self) -> np.ndarray:
        return np.array([-self.normal[1], self.normal[0]])

    @property
    def angle_deg(self) -> float:
        """Direction in degrees, in [0, 180)."""
        return float(np.degrees(np.arctan2(self.direction[1], self.direction[0])) % 180.0)

    def distance(self, points: np.ndarray) -> np.ndarray:
        """Signed distance of each point (positive on the normal's side)."""
        return points @ self.normal - self.offset

    def along(self, points: np.ndarray) -> np.ndarray:
        """Coordinate of each point's projection along the line."""
        return points @ self.direction

    def point_at(self, t: np.ndarray | float) -> np.ndarray:
        return self.offset * self.normal + np.multiply.outer(t, self.direction)

    def intersect(self, other: Line) -> np.ndarray | None:
        """The crossing point, None for (near-)parallel lines."""
        m = np.stack([self.normal, other.normal])
        if abs(np.linalg.det(m)) < 1e-9:
            return None
        return np.linalg.solve(m, [self.offset, other.offset])


def fit_line(points: np.ndarray) -> Line:
    """Total least squares: the line through the centroid along the principal direction."""
    centroid = points.mean(axis=0)
    _, _, vt = np.linalg.svd(points - centroid, full_matrices=False)
    normal = vt[-1] / np.linalg.norm(vt[-1])
    return Line(normal, float(normal @ centroid))


def iterations_needed(inlier_fraction: float, confidence: float, sample_size: int = 2) -> int:
    """RANSAC's iteration count for drawing one all-inlier sample with `confidence`."""
    good = inlier_fraction**sample_size
    if good >= 1.0:
        return 1
    if good <= 0.0:
        return np.iinfo(np.int32).max
    return int(np.ceil(np.log(1.0 - confidence) / np.log(1.0 - good)))


@dataclass
class RansacResult:
    line: Line
    inliers: np.ndarray  # mask over the input points
    iterations: int
    rmse: float  # of the inliers' distances to the line, m


def _scores(
    points: np.ndarray, normals: np.ndarray, offsets: np.ndarray, threshold: float, selection: str
) -> tuple[np.ndarray, np.ndarray]:
    """Per hypothesis: its inlier count and a secondary score to maximise."""
    dist = np.abs(normals @ points.T - offsets[:, None])  # (H, N)
    inlier = dist <= threshold
    count = inlier.sum(axis=1)
    if selection == "inliers":
        return count, count.astype(np.float64)
    if selection == "rmse":  # MSAC: truncated squared error over every point, smaller is better
        return count, -np.sqrt((np.minimum(dist, threshold) ** 2).mean(axis=1))
    span = [  # the study's "developed" model: the widest x or y extent of the inliers
        np.where(inlier, points[:, d], -np.inf).max(axis=1)
        - np.where(inlier, points[:, d], np.inf).min(axis=1)
        for d in range(2)
    ]
    return count, np.maximum(np.maximum(span[0], span[1]), 0.0)


def ransac_line(
    points: np.ndarray,
    threshold: float,
    rng: np.random.Generator,
    selection: Selection = "inliers",
    confidence: float = 0.99,
    max_iterations: int = 2000,
    min_inliers: int = 2,
    support: float = 0.5,
) -> RansacResult | None:
    """The best line through `points` (N, 2), refined by total least squares on its inliers;
    None where no model has `min_inliers` inliers.

    `inliers` takes the model with the most inliers; `extent` and `rmse` choose among the models
    with at least `support` times that many, the one whose inliers spread widest in x or y (a far
    wall over the face of a near cabinet, dense with returns) or with the least truncated RMSE.
    """
    n = len(points)
    if n < max(2, min_inliers):
        return None
    needed, done = max_iterations, 0
    counts, scores, models = [], [], []
    while done < min(needed, max_iterations):
        k = min(BATCH, max_iterations - done)
        i = rng.integers(0, n, k)
        j = (i + rng.integers(1, n, k)) % n  # a different second point
        d = points[j] - points[i]
        length = np.linalg.norm(d, axis=1)
        ok = length > 1e-12
        normals = np.column_stack([-d[ok, 1], d[ok, 0]]) / length[ok, None]
        offsets = np.einsum("ij,ij->i", normals, points[i[ok]])
        done += k
        count, score = _scores(points, normals, offsets, threshold, selection)
        counts.append(count)
        scores.append(score)
        models.append(np.column_stack([normals, offsets]))
        most = max(int(c.max()) for c in counts if c.size)
        needed = iterations_needed(most / n, confidence)
    count, score, model = np.concatenate(counts), np.concatenate(scores), np.concatenate(models)
    eligible = (count >= min_inliers) & (count >= support * count.max())
    if not eligible.any():
        return None
    h = int(np.argmax(np.where(eligible, score, -np.inf)))
    line = Line(model[h, :2], float(model[h, 2]))
    return refine_line(points, line, threshold, done)


def refine_line(
    points: np.ndarray, line: Line, threshold: float, iterations: int = 0
) -> RansacResult:
    """Total least squares on the points within `threshold` of `line`, repeated while that keeps
    as many inliers."""
    inliers = np.abs(line.distance(points)) <= threshold
    for _ in range(3):
        if inliers.sum() < 2:
            break
        refined = fit_line(points[inliers])
        now = np.abs(refined.distance(points)) <= threshold
        if now.sum() < inliers.sum():
            break
        line, inliers = refined, now
    rmse = float(np.sqrt(np.mean(line.distance(points[inliers]) ** 2))) if inliers.any() else 0.0
    return RansacResult(line, inliers, iterations, rmse)


@dataclass
class Segment:
    """A stretch of a line: its ends along the line and the points that support it."""

    line: Line
    start: float
    end: float
    points: int = 0

    @property
    def ends(self) -> np.ndarray:
        return self.line.point_at(np.array([self.start, self.end]))

    @property
    def length(self) -> float:
        return self.end - self.start

    def to_dict(self) -> dict[str, float | int | list[float]]:
        (x1, y1), (x2, y2) = self.ends
        return {
            "x1": float(x1),
            "y1": float(y1),
            "x2": float(x2),
            "y2": float(y2),
            "length_m": float(self.length),
            "angle_deg": self.line.angle_deg,
            "points": int(self.points),
        }


def gaps_along(
    t: np.ndarray, start: float, end: float, min_gap: float
) -> list[tuple[float, float]]:
    """Intervals of [start, end] longer than `min_gap` that hold none of the coordinates `t`."""
    edges = np.concatenate([[start], np.sort(t[(t >= start) & (t <= end)]), [end]])
    step = np.diff(edges)
    wide = np.flatnonzero(step > min_gap)
    return [(float(edges[k]), float(edges[k + 1])) for k in wide]


def sequential_lines(
    points: np.ndarray,
    threshold: float,
    rng: np.random.Generator,
    selection: Selection = "inliers",
    min_inliers: int = 20,
    max_lines: int = 20,
    max_gap: float = 0.3,
    confidence: float = 0.99,
) -> list[Segment]:
    """Sequential RANSAC: the best line, its inliers taken away, again, until too few remain.
    A line's inliers are cut into segments where they leave a gap wider than `max_gap`."""
    remaining = np.arange(len(points))
    segments: list[Segment] = []
    for _ in range(max_lines):
        found = ransac_line(
            points[remaining], threshold, rng, selection, confidence, min_inliers=min_inliers
        )
        if found is None:
            break
        members = remaining[found.inliers]
        t = np.sort(found.line.along(points[members]))
        cuts = np.flatnonzero(np.diff(t) > max_gap)
        for lo, hi in zip(np.r_[0, cuts + 1], np.r_[cuts, len(t) - 1], strict=True):
            if hi - lo + 1 >= min_inliers:
                segments.append(Segment(found.line, float(t[lo]), float(t[hi]), int(hi - lo + 1)))
        remaining = remaining[~found.inliers]
    return segments


def nearest_segment(points: np.ndarray, segments: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """For each point (N, 2): the distance to the nearest of `segments` (x1, y1, x2, y2) and that
    segment's index; one segment at a time, so memory stays with the points."""
    best = np.full(len(points), np.inf)
    which = np.zeros(len(points), np.int64)
    for k, (x1, y1, x2, y2) in enumerate(np.asarray(segments, dtype=np.float64).reshape(-1, 4)):
        a, e = np.array([x1, y1]), np.array([x2 - x1, y2 - y1])
        t = np.clip((points - a) @ e / max(e @ e, 1e-18), 0.0, 1.0)
        dist = np.linalg.norm(points - (a + t[:, None] * e), axis=1)
        closer = dist < best
        best[closer], which[closer] = dist[closer], k
    return best, which
