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
from pathlib import Path

import numpy as np

from slam.export.tile_store import TileStore, records, xyz
from slam.export.tiles import Tiling
from slam.geometry.voxel_grid import voxel_downsample_stamped
from slam.graph.submaps import Submap
from slam.outputs.map_json import MapExtent
from slam.outputs.ply import map_ply_dtype, write_map_ply_chunks

TILE = 10.0  # m: a tile's side; a tile with its margin holds this much of every submap seeing it
CHUNK = 1_000_000  # vertices copied into map.ply at a time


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
    stamps = np.asarray(stamps, dtype=np.float64)
    tiling = Tiling(TILE, 2 * voxel)
    origin = np.full(3, np.inf)
    with_intensity = with_time = bool(submaps)
    extent = MapExtent()
    with tempfile.TemporaryDirectory(prefix=".map-", dir=scratch) as folder:
        store = TileStore(Path(folder) / "tiles.bin", tiling)
        try:
            for s in submaps:  # each read once: a spilled submap is read from disk
                intensity, node = s.intensity, s.node
                with_intensity &= intensity is not None
                with_time &= node is not None
                chunk = records(
                    s.in_frame(poses[s.anchor]),
                    intensity,
                    stamps[node] if node is not None else None,
                )
                origin = np.minimum(origin, xyz(chunk).min(axis=0, initial=np.inf))
                store.add(chunk)
            dtype = map_ply_dtype(with_intensity, with_time)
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
