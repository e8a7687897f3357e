"""The tile store gives each tile with its margin as reading its neighbours' whole tiles would:
the tile's own points, then each neighbour's inside the margin, in `Tiling.neighbours` order,
each in the order the chunks were added."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from slam.export.tile_store import TileStore, records, xyz
from slam.export.tiles import Tiling, tile_runs


def chunks(rng: np.random.Generator) -> list[np.ndarray]:
    """Points over a few tiles, half of them on the tiles' edges and their margins' edges."""
    out = []
    for n in range(4):
        xy = rng.uniform(-25, 25, (3000, 2))
        xy[::2] = np.round(xy[::2] / 0.5) * 0.5  # on edges at 0.5 m steps: tiles and margins
        points = np.c_[xy, rng.uniform(0, 2, len(xy))]
        out.append(records(points, rng.uniform(0, 100, len(xy)), np.full(len(xy), float(n))))
    return out


@pytest.mark.parametrize("margin", [0.5, 12.0])  # a margin wider than a tile reaches two over
def test_a_tile_with_its_margin_is_its_points_then_its_neighbours_in_order(
    tmp_path: Path, margin: float
) -> None:
    tiling = Tiling(10.0, margin)
    added = chunks(np.random.default_rng(4))
    store = TileStore(tmp_path / "tiles.bin", tiling)
    for chunk in added:
        store.add(chunk)
    whole = np.concatenate(added)
    keys = tiling.keys(xyz(whole))
    of_tile = {}
    for key in {tuple(k) for k in keys.tolist()}:
        of_tile[key] = whole[np.all(keys == key, axis=1)]  # in the order added
    assert store.keys == sorted(of_tile)
    for key in store.keys:
        around = [of_tile.get(k, whole[:0]) for k in tiling.neighbours(key) if k != key]
        around = [a[tiling.in_margin(xyz(a), key)] for a in around]
        expected = np.concatenate([of_tile[key], *around])
        context, own = store.with_margin(key)
        assert own == len(of_tile[key]) and len(context) > own
        assert context.tobytes() == expected.tobytes()
        assert store.tile(key).tobytes() == of_tile[key].tobytes()
    store.close()
    assert not (tmp_path / "tiles.bin").exists()


def test_tile_runs_sort_the_points_by_tile_stably_negative_keys_too() -> None:
    xy = np.random.default_rng(3).uniform(-60.0, 45.0, (5000, 2))
    keys = Tiling(10.0, 0.2).keys(xy)
    order, starts, tiles = tile_runs(keys)
    np.testing.assert_array_equal(order, np.lexsort((keys[:, 1], keys[:, 0])))
    unique, counts = np.unique(keys, axis=0, return_counts=True)
    assert tiles == [tuple(k) for k in unique.tolist()] and len(tiles) == 121
    np.testing.assert_array_equal(np.diff(starts), counts)
    assert tile_runs(keys[:0])[2] == []
