"""map.ply written without the whole map in memory: every submap placed by its optimized anchor
and sorted into tiles on disk (slam/export/tile_store.py), then each tile's voxels averaged on
the grid of the whole map and appended to the file. What is held is one submap, or one tile
with its margin, whatever the length of the drive.

The grid starts at the map's lowest corner, as a downsampling of the whole cloud at once would
place it. A voxel belongs to the tile that holds its lower corner and is averaged there from
all its points (the margin reaches past the tile's edge by more than a voxel), so that each
voxel is written once, whole. The tiles hold the points in float32, as map.ply does."""

from __future__ import annotations

import tempfile
from collections.abc import Iterator
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from slam.export.tile_store import TileStore, records, xyz
from slam.export.tiles import Tiling, tile_counts
from slam.geometry.voxel_grid import voxel_downsample_stamped
from slam.graph.submaps import Submap
from slam.outputs.map_json import MapExtent
from slam.outputs.ply import map_ply_dtype, write_map_ply_chunks

TILE = 10.0  # m: a tile's side; a tile with its margin holds this much of every submap seeing it
CHUNK = 1_000_000  # vertices copied into map.ply at a time


@dataclass
class _PlacedSubmaps:
    """The submaps in the map frame, one at a time, with their intensity and first stamps
    where every submap has them (as float32, the precision the tiles keep)."""

    submaps: list[Submap]
    poses: np.ndarray
    stamps: np.ndarray
    with_intensity: bool = True
    with_time: bool = True

    def __post_init__(self) -> None:
        self.with_intensity = all(s.intensity is not None for s in self.submaps)
        self.with_time = all(s.node is not None for s in self.submaps)

    def __iter__(self) -> Iterator[np.ndarray]:
        for s in self.submaps:
            points = s.in_frame(self.poses[s.anchor])
            intensity = s.intensity if self.with_intensity else None
            time = self.stamps[s.node] if self.with_time else None
            yield records(points, intensity, time)


def write_map_stream(
    path: Path,
    submaps: list[Submap],
    poses: np.ndarray,
    stamps: np.ndarray,
    voxel: float,
    scratch: Path,
) -> MapExtent:
    """Write map.ply at `path` (atomically) from `submaps` placed by `poses`, each point stamped
    with the `stamps` of the scan node that first saw it; the tiles and the vertices wait in
    a temporary folder in `scratch`. Returns the map's count and bounds."""
    placed = _PlacedSubmaps(submaps, poses, np.asarray(stamps, dtype=np.float64))
    dtype = map_ply_dtype(
        placed.with_intensity and bool(submaps), placed.with_time and bool(submaps)
    )
    tiling = Tiling(TILE, 2 * voxel)
    counts: dict[tuple[int, int], int] = {}
    origin = np.full(3, np.inf)
    for chunk in placed:
        points = xyz(chunk)
        origin = np.minimum(origin, points.min(axis=0, initial=np.inf))
        for key, k in tile_counts(tiling.keys(points)).items():
            counts[key] = counts.get(key, 0) + k
    extent = MapExtent()
    with tempfile.TemporaryDirectory(prefix=".map-", dir=scratch) as folder:
        store = TileStore(Path(folder) / "tiles.bin", tiling, counts)
        try:
            for chunk in placed:
                store.add(chunk)
            vertices = Path(folder) / "vertices.bin"
            with open(vertices, "wb") as f:
                for key in store.keys:
                    centroids, tile = _tile_voxels(store, key, origin, voxel, dtype)
                    extent.add(centroids)
                    tile.tofile(f)
        finally:
            store.close()
        write_map_ply_chunks(path, extent.count, dtype, _read(vertices, dtype, extent.count))
    return extent


def _tile_voxels(
    store: TileStore, key: tuple[int, int], origin: np.ndarray, voxel: float, dtype: np.dtype
) -> tuple[np.ndarray, np.ndarray]:
    """The voxels whose lower corner lies in tile `key`: their centroids (float64) and their
    vertices as map.ply records them."""
    context, _ = store.with_margin(key)
    points = xyz(context)
    corner = origin[:2] + np.floor((points[:, :2] - origin[:2]) / voxel) * voxel
    mine = np.all(store.tiling.keys(corner) == key, axis=1)
    chunk = context[mine]
    has_intensity, has_time = "intensity" in dtype.names, "time" in dtype.names
    centroids, intensity, time = voxel_downsample_stamped(
        points[mine],
        voxel,
        chunk["intensity"] if has_intensity else None,
        chunk["time"] if has_time else None,
        origin,
    )
    vertices = np.empty(len(centroids), dtype)
    for d, name in enumerate("xyz"):
        vertices[name] = centroids[:, d]
    if has_intensity:
        vertices["intensity"] = intensity
    if has_time:
        vertices["time"] = time
    return centroids, vertices


def _read(path: Path, dtype: np.dtype, count: int) -> Iterator[np.ndarray]:
    with open(path, "rb") as f:
        for _ in range(0, count, CHUNK):
            yield np.fromfile(f, dtype=dtype, count=CHUNK)
