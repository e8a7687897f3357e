"""An occupancy grid from rays, written in ROS `map_server` format (PGM + YAML).

Every cell a ray crosses before its return counts a miss, the cell of a kept return a hit. A
cell's occupancy is the log-odds sum of its hits and misses, with Cartographer's 2D defaults
(a hit says 0.55, a miss 0.49): a wall seen at grazing angles, crossed by many rays that end a
little farther along it, stays a wall. Thresholded as map_server's trinary mode reads it.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import numpy as np
import yaml
from numba import njit

from slam.io.atomic import atomic_path

FREE, OCCUPIED, UNKNOWN = 254, 0, 205  # map_server's trinary pixel values (negate: 0)


@dataclass
class OccupancyGrid:
    hits: np.ndarray  # (rows, cols), row 0 at the lowest y
    misses: np.ndarray
    origin: np.ndarray  # (x, y) of cell (0, 0)'s lower-left corner
    resolution: float
    hit_probability: float = 0.55
    miss_probability: float = 0.49

    def occupancy(self) -> np.ndarray:
        """Probability of being occupied, NaN where no ray came."""
        logit = lambda p: np.log(p / (1 - p))  # noqa: E731
        odds = self.hits * logit(self.hit_probability) + self.misses * logit(self.miss_probability)
        with np.errstate(over="ignore"):
            p = 1.0 / (1.0 + np.exp(-odds))
        return np.where(self.hits + self.misses > 0, p, np.nan)

    def trinary(self, occupied_thresh: float = 0.65, free_thresh: float = 0.196) -> np.ndarray:
        """Pixel values, row 0 at the top (the image's first row is the map's highest y)."""
        p = self.occupancy()
        image = np.full(p.shape, UNKNOWN, np.uint8)
        image[p > occupied_thresh] = OCCUPIED
        image[p < free_thresh] = FREE
        return image[::-1]


@njit(cache=True, nogil=True)
def _trace(origins, ends, lo, resolution, cols, rows, misses):  # pragma: no cover - compiled
    """Amanatides-Woo traversal: one miss in every cell a ray crosses before its end cell."""
    for k in range(origins.shape[0]):
        x0 = (origins[k, 0] - lo[0]) / resolution
        y0 = (origins[k, 1] - lo[1]) / resolution
        x1 = (ends[k, 0] - lo[0]) / resolution
        y1 = (ends[k, 1] - lo[1]) / resolution
        i, j = int(np.floor(x0)), int(np.floor(y0))
        i_end, j_end = int(np.floor(x1)), int(np.floor(y1))
        dx, dy = x1 - x0, y1 - y0
        step_i = 1 if dx > 0 else -1
        step_j = 1 if dy > 0 else -1
        t_dx = abs(1.0 / dx) if dx != 0 else np.inf
        t_dy = abs(1.0 / dy) if dy != 0 else np.inf
        t_x = ((i + 1 - x0) if dx > 0 else (x0 - i)) * t_dx
        t_y = ((j + 1 - y0) if dy > 0 else (y0 - j)) * t_dy
        for _ in range(abs(i_end - i) + abs(j_end - j) + 1):
            if i == i_end and j == j_end:
                break
            if 0 <= i < cols and 0 <= j < rows:
                misses[j * cols + i] += 1
            if t_x < t_y:
                i += step_i
                t_x += t_dx
            else:
                j += step_j
                t_y += t_dy


def build_grid(
    points: np.ndarray,
    origins: np.ndarray,
    hit_mask: np.ndarray,
    resolution: float,
    hit_probability: float = 0.55,
    miss_probability: float = 0.49,
) -> OccupancyGrid:
    """Trace every ray from its origin to one cell short of its return (so that the noise of
    returns on a thin wall, seen from both sides, does not clear the wall's own cells); returns
    where `hit_mask` is False (noise) clear the space before them but mark nothing."""
    points = np.ascontiguousarray(points, np.float64)
    origins = np.ascontiguousarray(origins, np.float64)
    both = np.vstack([points, origins]) if len(points) else np.zeros((1, 2))
    lo = np.floor(both.min(axis=0) / resolution) * resolution - resolution
    hi = both.max(axis=0) + resolution
    cols, rows = (np.ceil((hi - lo) / resolution).astype(int) + 1).tolist()
    ij = np.floor((points[hit_mask] - lo) / resolution).astype(np.int64)
    hits = np.bincount(ij[:, 1] * cols + ij[:, 0], minlength=rows * cols)
    misses = np.zeros(rows * cols, np.int64)
    length = np.linalg.norm(points - origins, axis=1)
    short = np.clip((length - resolution) / np.maximum(length, 1e-12), 0.0, 1.0)[:, None]
    _trace(origins, origins + short * (points - origins), lo, float(resolution), cols, rows, misses)
    return OccupancyGrid(
        hits.reshape(rows, cols),
        misses.reshape(rows, cols),
        lo,
        resolution,
        hit_probability,
        miss_probability,
    )


def write_map_server(
    stem: Path, grid: OccupancyGrid, occupied_thresh: float = 0.65, free_thresh: float = 0.196
) -> tuple[Path, Path]:
    """`stem`.pgm (binary P5) and `stem`.yaml as map_server and nav2's map_server load them."""
    image = grid.trinary(occupied_thresh, free_thresh)
    pgm, meta = stem.with_suffix(".pgm"), stem.with_suffix(".yaml")
    with atomic_path(pgm) as tmp:
        rows, cols = image.shape
        header = f"P5\n# solarslam map2d\n{cols} {rows}\n255\n".encode("ascii")
        tmp.write_bytes(header + image.tobytes())
    info = {
        "image": pgm.name,
        "mode": "trinary",
        "resolution": float(grid.resolution),
        "origin": [float(grid.origin[0]), float(grid.origin[1]), 0.0],
        "negate": 0,
        "occupied_thresh": occupied_thresh,
        "free_thresh": free_thresh,
    }
    with atomic_path(meta) as tmp:
        tmp.write_text(yaml.safe_dump(info, sort_keys=False))
    return pgm, meta


def read_pgm(path: Path) -> np.ndarray:
    """A binary (P5) 8-bit PGM as written above: rows top to bottom."""
    data = path.read_bytes()
    tokens: list[bytes] = []
    pos = 0
    while len(tokens) < 4:
        while data[pos : pos + 1].isspace():
            pos += 1
        if data[pos : pos + 1] == b"#":
            pos = data.index(b"\n", pos) + 1
            continue
        end = pos
        while not data[end : end + 1].isspace():
            end += 1
        tokens.append(data[pos:end])
        pos = end
    if tokens[0] != b"P5" or tokens[3] != b"255":
        raise ValueError(f"{path}: not an 8-bit binary PGM")
    cols, rows = int(tokens[1]), int(tokens[2])
    return np.frombuffer(data[pos + 1 : pos + 1 + rows * cols], np.uint8).reshape(rows, cols)
