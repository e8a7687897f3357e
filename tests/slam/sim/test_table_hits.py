# ruff: noqa: E741  (O and D: ray origins and directions, as in slam/sim/raycast.py)
"""The compiled table kernel against the array formulation it replaces (kept here as the
reference): the same hits, to the bit, on random rays through a small park."""

from __future__ import annotations

from collections.abc import Callable

import numpy as np
import pytest

from slam.sim.config import SimConfig
from slam.sim.raycast import Hits
from slam.sim.scene import NONE, PANEL, POLE, RAIL, Row, Scene
from slam.sim.table_hits import TableGeometry, panel_cosines, table_hits

_EPS = 1e-9

# -- the reference: rows one by one, each structure over arrays of rays ---------------------------


class RefHits(Hits):
    def subset(self, idx: np.ndarray) -> RefHits:
        return RefHits(self.t[idx], self.cls[idx], self.cos_inc[idx])

    def put(self, idx: np.ndarray, sub: Hits) -> None:
        self.t[idx], self.cls[idx], self.cos_inc[idx] = sub.t, sub.cls, sub.cos_inc


def reference_rows(
    scene: Scene,
    O: np.ndarray,
    D: np.ndarray,
    hits: RefHits,
    first_row: np.ndarray,
    last_row: np.ndarray,
    centre_y: float,
) -> None:
    for r in sorted(range(len(scene.rows)), key=lambda i: abs(scene.rows[i].y - centre_y)):
        row = scene.rows[r]
        alive = np.flatnonzero((first_row <= r) & (last_row >= r))
        if alive.size == 0:
            continue
        o, d = O[alive], D[alive]
        sub = hits.subset(alive)
        _panels(scene, row, o, d, sub)
        for line in range(2):
            width = _line_width(scene)
            band = _band(o, d, row.pole_lines[line] - width, row.pole_lines[line] + width, sub.t)
            if band.size:
                ob, db = o[band], d[band]
                near_line = sub.subset(band)
                _poles(scene, row, line, ob, db, near_line)
                _rails(scene, row, line, ob, db, near_line)
                sub.put(band, near_line)
        hits.put(alive, sub)


def _line_width(scene: Scene) -> float:
    return max(scene.config.park.pole_radius, scene.config.park.rail_radius)


def _band(O: np.ndarray, D: np.ndarray, y0: float, y1: float, t_best: np.ndarray) -> np.ndarray:
    """Rays that are inside the band y0 <= y <= y1 somewhere between 0 and their current hit."""
    dy = np.where(np.abs(D[:, 1]) > _EPS, D[:, 1], _EPS)
    ta = (y0 - O[:, 1]) / dy
    tb = (y1 - O[:, 1]) / dy
    t_in = np.minimum(ta, tb)
    t_out = np.maximum(ta, tb)
    return np.flatnonzero((t_out > 0) & (t_in < t_best))


def _nearest_table(row: Row, x: np.ndarray) -> np.ndarray:
    """Index of the table at x or, in a gap, of the nearer one."""
    middles = (row.table_x1[:-1] + row.table_x0[1:]) / 2
    return np.searchsorted(middles, x)


# A table surface in the frame sheared onto its base line: (rays, lift, climb) -> (t, hit), where
# lift is each ray's height above the base line at its origin and climb that height's rate along it.
Surface = Callable[[np.ndarray | slice, np.ndarray, np.ndarray], tuple[np.ndarray, np.ndarray]]


def _on_tables(
    row: Row, O: np.ndarray, D: np.ndarray, surface: Surface
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Distance to each ray's hit on a surface that every table of the row carries along its
    base line, whether it hit, and the table. The row's trend line guesses where a ray meets the
    tables; the table nearest that guess gives the hit, and where that lands off its table, the
    table it lands on or the one across the gap."""
    x0, x1, grade = row.table_x0, row.table_x1, row.table_grade
    z0 = row.table_base - grade * (x0 + x1) / 2  # each base line's height at x = 0

    def on(
        rays: np.ndarray | slice, k: np.ndarray
    ) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
        """Hits on tables k, where each lands (-1 west of its table, 1 east, 0 on it), its x."""
        g = grade[k]
        t, hit = surface(rays, O[rays, 2] - z0[k] - g * O[rays, 0], D[rays, 2] - g * D[rays, 0])
        x = O[rays, 0] + t * D[rays, 0]
        return t, hit, (x > x1[k]).astype(np.int8) - (x < x0[k]), x

    rays = slice(None)  # all of them
    height, trend = row.trend
    t, _ = surface(rays, O[:, 2] - height - trend * O[:, 0], D[:, 2] - trend * D[:, 0])
    k = _nearest_table(row, O[:, 0] + t * D[:, 0])
    t, hit, off, x = on(rays, k)
    # Landed on another table, or in the gap next to this one: that table, or the one across.
    near = _nearest_table(row, x)
    nxt = np.where(near != k, near, k + off)
    moved = np.flatnonzero((nxt != k) & (nxt >= 0) & (nxt < x0.size))
    if moved.size:
        k[moved] = nxt[moved]
        t[moved], hit[moved], off[moved], _ = on(moved, k[moved])
    return t, hit & (off == 0), k


def _panels(scene: Scene, row: Row, O: np.ndarray, D: np.ndarray, hits: Hits) -> None:
    idx = _band(O, D, row.y_low, row.y_high, hits.t)
    if idx.size == 0:
        return
    o, d = O[idx], D[idx]
    tan = np.tan(scene.tilt)
    low_edge = scene.config.park.low_edge

    def panel(
        rays: np.ndarray | slice, lift: np.ndarray, climb: np.ndarray
    ) -> tuple[np.ndarray, np.ndarray]:
        # the panel rises by tan(tilt) per metre north of its low edge
        closing = climb - d[rays, 1] * tan
        closing = np.where(np.abs(closing) > _EPS, closing, _EPS)
        t = (low_edge + (o[rays, 1] - row.y_low) * tan - lift) / closing
        y = o[rays, 1] + t * d[rays, 1]
        return t, (t > 0) & (y >= row.y_low) & (y <= row.y_high)

    t, ok, k = _on_tables(row, o, d, panel)
    cos_inc = np.abs(np.einsum("ij,ij->i", d[ok], scene.panel_normals(row, k[ok])))
    hits.take(idx[ok], t[ok], PANEL, cos_inc)


def _poles(scene: Scene, row: Row, line: int, O: np.ndarray, D: np.ndarray, hits: Hits) -> None:
    r = scene.config.park.pole_radius
    yl = row.pole_lines[line]
    idx = np.arange(O.shape[0])
    o, d = O, D
    dy = np.where(np.abs(d[:, 1]) > _EPS, d[:, 1], _EPS)
    ta, tb = (yl - r - o[:, 1]) / dy, (yl + r - o[:, 1]) / dy
    xa, xb = o[:, 0] + ta * d[:, 0], o[:, 0] + tb * d[:, 0]
    lo, hi = np.minimum(xa, xb) - r, np.maximum(xa, xb) + r
    forward = d[:, 0] >= 0
    first = np.where(forward, np.searchsorted(row.pole_x, lo), np.searchsorted(row.pole_x, hi) - 1)
    step = np.where(forward, 1, -1)
    todo = np.arange(idx.size)
    for attempt in range(2):  # the first pole along the ray, or the next if the ray passes over it
        k = first[todo] + attempt * step[todo]
        inside = (k >= 0) & (k < row.pole_x.size)
        todo, k = todo[inside], k[inside]
        near = (row.pole_x[k] >= lo[todo]) & (row.pole_x[k] <= hi[todo])
        todo, k = todo[near], k[near]
        if todo.size == 0:
            return
        oo, dd = o[todo], d[todo]
        cx, cy = oo[:, 0] - row.pole_x[k], oo[:, 1] - yl
        a = np.maximum(dd[:, 0] ** 2 + dd[:, 1] ** 2, _EPS)
        b = cx * dd[:, 0] + cy * dd[:, 1]
        disc = b * b - a * (cx**2 + cy**2 - r**2)
        t = (-b - np.sqrt(np.maximum(disc, 0))) / a
        z = oo[:, 2] + t * dd[:, 2]
        z_top = scene.panel_z(row, row.pole_table[k], row.pole_x[k], np.full(k.size, yl)) - 0.05
        valid = (disc >= 0) & (t > 0) & (z >= row.pole_ground[line][k]) & (z <= z_top)
        nx, ny = (cx + t * dd[:, 0]) / r, (cy + t * dd[:, 1]) / r
        cos_inc = np.abs(nx * dd[:, 0] + ny * dd[:, 1])
        hits.take(idx[todo[valid]], t[valid], POLE, cos_inc[valid])
        todo = todo[~valid & (disc >= 0)]  # passed over or under this pole: try the next one


def _rails(scene: Scene, row: Row, line: int, O: np.ndarray, D: np.ndarray, hits: Hits) -> None:
    """A rail under the panel above each pole line, along every table and with its grade (in the
    sheared frame a horizontal cylinder; its radius across the rail shrinks by grade²/2)."""
    r = scene.config.park.rail_radius
    yl = row.pole_lines[line]
    park = scene.config.park
    above_base = park.low_edge + (yl - row.y_low) * np.tan(scene.tilt) - 0.05 - r

    def rail(
        rays: np.ndarray | slice, lift: np.ndarray, climb: np.ndarray
    ) -> tuple[np.ndarray, np.ndarray]:
        cy, cz = O[rays, 1] - yl, lift - above_base
        dy = D[rays, 1]
        a = np.maximum(dy**2 + climb**2, _EPS)
        b = cy * dy + cz * climb
        disc = b * b - a * (cy**2 + cz**2 - r**2)
        t = (-b - np.sqrt(np.maximum(disc, 0))) / a
        return t, (disc >= 0) & (t > 0)

    t, ok, k = _on_tables(row, O, D, rail)
    o, d, t, k = O[ok], D[ok], t[ok], k[ok]
    py = o[:, 1] + t * d[:, 1] - yl
    pz = o[:, 2] + t * d[:, 2] - scene.base_z(row, k, o[:, 0] + t * d[:, 0]) - above_base
    cos_inc = np.abs(py * d[:, 1] + pz * (d[:, 2] - row.table_grade[k] * d[:, 0])) / r
    hits.take(np.flatnonzero(ok), t, RAIL, cos_inc)


# -- the check --------------------------------------------------------------------------------------


def random_rays(scene: Scene, rng: np.random.Generator, n: int) -> tuple[np.ndarray, ...]:
    """Rays from mower height in and around the rows, most of them level or falling, with a
    current hit (some none) and the rows each may cross."""
    park = scene.config.park
    origins = np.c_[
        rng.uniform(scene.x_min - 3, scene.x_max + 3, n),
        rng.uniform(scene.y_min - 2, scene.y_max + 2, n),
        rng.uniform(0.3, 2.5, n),
    ]
    directions = rng.normal(size=(n, 3)) * (1.0, 1.0, 0.4)
    directions /= np.linalg.norm(directions, axis=1, keepdims=True)
    t = np.where(rng.random(n) < 0.3, np.inf, rng.uniform(0.5, 40.0, n))
    cls = np.where(np.isfinite(t), 1, NONE).astype(np.uint8)
    y_end = origins[:, 1] + np.minimum(t, 60.0) * directions[:, 1]
    first = np.floor((np.minimum(origins[:, 1], y_end) - scene.rows[0].y) / park.row_spacing)
    last = np.ceil((np.maximum(origins[:, 1], y_end) - scene.rows[0].y) / park.row_spacing)
    return origins, directions, t, cls, first, last


@pytest.mark.parametrize(
    "sections",
    [
        {"seed": 3},
        {"seed": 8, "ground": {"terrain": "hillside"}, "park": {"row_length": 26}},
    ],
)
def test_kernel_gives_the_reference_hits_bit_for_bit(sections: dict) -> None:
    scene = Scene(SimConfig.model_validate(sections))
    rng = np.random.default_rng(11)
    O, D, t, cls, first, last = random_rays(scene, rng, 4000)
    centre_y = float(rng.uniform(scene.y_min, scene.y_max))
    expected = RefHits(t.copy(), cls.copy(), np.zeros(t.size))
    reference_rows(scene, O, D, expected, first, last, centre_y)
    got = Hits(t.copy(), cls.copy(), np.zeros(t.size))
    order = np.array(sorted(range(len(scene.rows)), key=lambda i: abs(scene.rows[i].y - centre_y)))
    rows, tables = table_hits(
        TableGeometry.of(scene), O, D, got.t, got.cls, got.cos_inc, first, last, order
    )
    panel_cosines(scene, D, got.cls, got.cos_inc, rows, tables)
    for structure in (PANEL, POLE, RAIL):  # the rays do meet every structure
        assert (expected.cls == structure).sum() > 10
    np.testing.assert_array_equal(got.cls, expected.cls)
    np.testing.assert_array_equal(got.t, expected.t)
    np.testing.assert_array_equal(got.cos_inc, expected.cos_inc)
