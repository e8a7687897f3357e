"""Rays against the rows of tables (panels, poles, rails), compiled: one pass per ray over the rows
it can reach, instead of a dozen array passes per row.

Every distance is computed with the same operations in the same order as the array formulation
(`slam.sim.raycast`'s structure by structure), so the hits are the same to the bit. The panel's
incidence cosine is left to the caller (`panel_cosines`): numpy's three-term dot product sums in
an order of its own.
"""

from __future__ import annotations

from dataclasses import dataclass

import numba
import numpy as np

from slam.sim.scene import PANEL, POLE, RAIL, Scene

_EPS = 1e-9


@dataclass(frozen=True)
class TableGeometry:
    """The rows' tables as flat arrays (every row has the same tables and poles along x)."""

    x0: np.ndarray  # (tables,) start of each table along x
    x1: np.ndarray
    centre: np.ndarray  # (x0 + x1) / 2
    middles: np.ndarray  # (tables - 1,) between neighbouring tables
    base: np.ndarray  # (rows, tables) base line height at the table centre
    grade: np.ndarray  # (rows, tables)
    z0: np.ndarray  # (rows, tables) base line height at x = 0
    y_band: np.ndarray  # (rows, 2) south and north edge
    trend: np.ndarray  # (rows, 2) the row's base line: height at x = 0, grade
    lines: np.ndarray  # (rows, 2) y of the pole lines
    above_base: np.ndarray  # (rows, 2) rail axis height above the base line, per line
    pole_x: np.ndarray  # (poles,)
    pole_table: np.ndarray  # (poles,)
    pole_ground: np.ndarray  # (rows, 2, poles)
    scalars: np.ndarray  # tan(tilt), low edge, pole radius, rail radius, their squares, line width

    @classmethod
    def of(cls, scene: Scene) -> TableGeometry:
        park = scene.config.park
        rows = scene.rows
        x0, x1 = rows[0].table_x0, rows[0].table_x1
        tan = np.tan(scene.tilt)
        pole_r, rail_r = park.pole_radius, park.rail_radius
        above = [
            [
                park.low_edge + (yl - row.y_low) * np.tan(scene.tilt) - 0.05 - rail_r
                for yl in row.pole_lines
            ]
            for row in rows
        ]
        return cls(
            x0=x0,
            x1=x1,
            centre=(x0 + x1) / 2,
            middles=(x1[:-1] + x0[1:]) / 2,
            base=np.array([row.table_base for row in rows]),
            grade=np.array([row.table_grade for row in rows]),
            z0=np.array([row.table_base - row.table_grade * (x0 + x1) / 2 for row in rows]),
            y_band=np.array([(row.y_low, row.y_high) for row in rows]),
            trend=np.array([row.trend for row in rows], dtype=np.float64),
            lines=np.array([row.pole_lines for row in rows], dtype=np.float64),
            above_base=np.array(above, dtype=np.float64),
            pole_x=rows[0].pole_x,
            pole_table=rows[0].pole_table.astype(np.intp),
            pole_ground=np.array([row.pole_ground for row in rows]),
            scalars=np.array(
                [
                    tan,
                    park.low_edge,
                    pole_r,
                    rail_r,
                    pole_r**2,
                    rail_r**2,
                    max(pole_r, rail_r),
                ]
            ),
        )


def table_hits(
    geometry: TableGeometry,
    origins: np.ndarray,
    directions: np.ndarray,
    t: np.ndarray,
    cls: np.ndarray,
    cos_inc: np.ndarray,
    first_row: np.ndarray,
    last_row: np.ndarray,
    order: np.ndarray,
) -> tuple[np.ndarray, np.ndarray]:
    """Take the nearer of each ray's hit (t, cls, cos_inc, updated in place) and its hits on the
    rows' panels, poles and rails, rows in `order`, ray i only on rows first_row[i]..last_row[i].
    Returns the row and table of each ray's last panel hit (-1: none), for `panel_cosines`."""
    g = geometry
    panel_row = np.full(t.size, -1, np.intp)
    panel_table = np.full(t.size, -1, np.intp)
    _cast_rows(
        origins, directions, t, cls, cos_inc, panel_row, panel_table, first_row, last_row, order.astype(np.intp),
        g.x0, g.x1, g.centre, g.middles, g.base, g.grade, g.z0, g.y_band, g.trend, g.lines,
        g.above_base, g.pole_x, g.pole_table, g.pole_ground, g.scalars,
    )  # fmt: skip
    return panel_row, panel_table


def panel_cosines(
    scene: Scene,
    D: np.ndarray,
    cls: np.ndarray,
    cos_inc: np.ndarray,
    panel_row: np.ndarray,
    panel_table: np.ndarray,
) -> None:
    """The incidence cosine of every ray that ends on a panel, from its table's normal."""
    on_panel = np.flatnonzero(cls == PANEL)
    rows = panel_row[on_panel]
    for r in np.unique(rows):
        idx = on_panel[rows == r]
        normals = scene.panel_normals(scene.rows[r], panel_table[idx])
        cos_inc[idx] = np.abs(np.einsum("ij,ij->i", D[idx], normals))


@numba.njit(cache=True, inline="always", error_model="numpy")
def _minimum(a: float, b: float) -> float:
    return a if (a <= b or a != a) else b  # numpy's, NaN first


@numba.njit(cache=True, inline="always", error_model="numpy")
def _maximum(a: float, b: float) -> float:
    return a if (a >= b or a != a) else b


@numba.njit(cache=True, inline="always", error_model="numpy")
def _nonzero(v: float) -> float:
    return v if abs(v) > _EPS else _EPS


@numba.njit(cache=True, error_model="numpy")
def _searchsorted(a: np.ndarray, v: float) -> int:
    """numpy's searchsorted (side left), NaN after every number."""
    lo, hi = 0, a.size
    while lo < hi:
        mid = (lo + hi) // 2
        if a[mid] < v or (v != v and a[mid] == a[mid]):
            lo = mid + 1
        else:
            hi = mid
    return lo


@numba.njit(cache=True, inline="always", error_model="numpy")
def _in_band(o1: float, d1: float, y0: float, y1: float, t_best: float) -> bool:
    dy = _nonzero(d1)
    ta = (y0 - o1) / dy
    tb = (y1 - o1) / dy
    return _maximum(ta, tb) > 0 and _minimum(ta, tb) < t_best


@numba.njit(cache=True, inline="always", error_model="numpy")
def _surface(
    kind: int,
    o1: float,
    d1: float,
    lift: float,
    climb: float,
    y_low: float,
    y_high: float,
    tan: float,
    low_edge: float,
    yl: float,
    above: float,
    r2: float,
) -> tuple[float, bool]:
    """A table surface in the frame sheared onto its base line: the panel (kind 0) or a rail."""
    if kind == 0:
        closing = _nonzero(climb - d1 * tan)
        t = (low_edge + (o1 - y_low) * tan - lift) / closing
        y = o1 + t * d1
        return t, (t > 0) and (y >= y_low) and (y <= y_high)
    cy = o1 - yl
    cz = lift - above
    a = _maximum(d1 * d1 + climb * climb, _EPS)
    b = cy * d1 + cz * climb
    disc = b * b - a * (cy * cy + cz * cz - r2)
    t = (-b - np.sqrt(_maximum(disc, 0.0))) / a
    return t, (disc >= 0) and (t > 0)


@numba.njit(cache=True, inline="always", error_model="numpy")
def _on_tables(
    kind: int,
    o0: float,
    o1: float,
    o2: float,
    d0: float,
    d1: float,
    d2: float,
    r: int,
    x0: np.ndarray,
    x1: np.ndarray,
    middles: np.ndarray,
    grade: np.ndarray,
    z0: np.ndarray,
    trend_h: float,
    trend_g: float,
    y_low: float,
    y_high: float,
    tan: float,
    low_edge: float,
    yl: float,
    above: float,
    r2: float,
) -> tuple[float, bool, int]:
    """Distance to the ray's hit on the surface every table carries, whether it hit, the table:
    the row's trend line guesses the table, the hit's x corrects it once."""
    t, _ = _surface(
        kind, o1, d1, o2 - trend_h - trend_g * o0, d2 - trend_g * d0,
        y_low, y_high, tan, low_edge, yl, above, r2,
    )  # fmt: skip
    k = _searchsorted(middles, o0 + t * d0)
    hit, off = False, 0
    for attempt in range(2):
        g = grade[r, k]
        t, hit = _surface(
            kind, o1, d1, o2 - z0[r, k] - g * o0, d2 - g * d0,
            y_low, y_high, tan, low_edge, yl, above, r2,
        )  # fmt: skip
        x = o0 + t * d0
        off = (1 if x > x1[k] else 0) - (1 if x < x0[k] else 0)
        if attempt == 1:
            break
        near = _searchsorted(middles, x)
        nxt = near if near != k else k + off
        if nxt == k or nxt < 0 or nxt >= x0.size:
            break
        k = nxt
    return t, hit and off == 0, k


@numba.njit(cache=True, error_model="numpy")
def _cast_rows(
    origins, directions, t_best, cls, cos_inc, panel_row, panel_table, first_row, last_row, order,
    x0, x1, centre, middles, base, grade, z0, y_band, trend, lines, above_base,
    pole_x, pole_table, pole_ground, scalars,
):  # fmt: skip
    tan, low_edge, pole_r, rail_r, pole_r2, rail_r2, width = (
        scalars[0], scalars[1], scalars[2], scalars[3], scalars[4], scalars[5], scalars[6],
    )  # fmt: skip
    for i in range(origins.shape[0]):
        o0, o1, o2 = origins[i, 0], origins[i, 1], origins[i, 2]
        d0, d1, d2 = directions[i, 0], directions[i, 1], directions[i, 2]
        for r in order:
            if not (first_row[i] <= r and last_row[i] >= r):
                continue
            y_low, y_high = y_band[r, 0], y_band[r, 1]
            if _in_band(o1, d1, y_low, y_high, t_best[i]):
                t, ok, k = _on_tables(
                    0, o0, o1, o2, d0, d1, d2, r, x0, x1, middles, grade, z0, trend[r, 0], trend[r, 1],
                    y_low, y_high, tan, low_edge, 0.0, 0.0, 0.0,
                )  # fmt: skip
                if ok and t < t_best[i]:
                    t_best[i], cls[i] = t, PANEL
                    panel_row[i], panel_table[i] = r, k
            for line in range(2):
                yl = lines[r, line]
                if not _in_band(o1, d1, yl - width, yl + width, t_best[i]):
                    continue
                _pole(
                    i, o0, o1, o2, d0, d1, d2, yl, pole_r, pole_r2, pole_x, pole_table,
                    pole_ground, r, line, base, grade, centre, y_low, tan, low_edge,
                    t_best, cls, cos_inc,
                )  # fmt: skip
                above = above_base[r, line]
                t, ok, k = _on_tables(
                    1, o0, o1, o2, d0, d1, d2, r, x0, x1, middles, grade, z0, trend[r, 0], trend[r, 1],
                    y_low, y_high, tan, low_edge, yl, above, rail_r2,
                )  # fmt: skip
                if ok and t < t_best[i]:
                    py = o1 + t * d1 - yl
                    bz = base[r, k] + grade[r, k] * (o0 + t * d0 - centre[k])
                    pz = o2 + t * d2 - bz - above
                    t_best[i], cls[i] = t, RAIL
                    cos_inc[i] = abs(py * d1 + pz * (d2 - grade[r, k] * d0)) / rail_r


@numba.njit(cache=True, inline="always", error_model="numpy")
def _pole(
    i, o0, o1, o2, d0, d1, d2, yl, r, r2, pole_x, pole_table, pole_ground, row, line, base, grade,
    centre, y_low, tan, low_edge, t_best, cls, cos_inc,
):  # fmt: skip
    """The first pole of a line along the ray, or the next if the ray passes over or under it."""
    dy = _nonzero(d1)
    ta, tb = (yl - r - o1) / dy, (yl + r - o1) / dy
    xa, xb = o0 + ta * d0, o0 + tb * d0
    lo, hi = _minimum(xa, xb) - r, _maximum(xa, xb) + r
    forward = d0 >= 0
    first = _searchsorted(pole_x, lo) if forward else _searchsorted(pole_x, hi) - 1
    step = 1 if forward else -1
    for attempt in range(2):
        k = first + attempt * step
        if k < 0 or k >= pole_x.size:
            return
        px = pole_x[k]
        if not (px >= lo and px <= hi):
            return
        cx, cy = o0 - px, o1 - yl
        a = _maximum(d0 * d0 + d1 * d1, _EPS)
        b = cx * d0 + cy * d1
        disc = b * b - a * (cx * cx + cy * cy - r2)
        t = (-b - np.sqrt(_maximum(disc, 0.0))) / a
        z = o2 + t * d2
        table = pole_table[k]
        z_top = (
            base[row, table]
            + grade[row, table] * (px - centre[table])
            + low_edge
            + (yl - y_low) * tan
        )
        z_top = z_top - 0.05
        if disc >= 0 and t > 0 and z >= pole_ground[row, line, k] and z <= z_top:
            if t < t_best[i]:
                nx, ny = (cx + t * d0) / r, (cy + t * d1) / r
                t_best[i], cls[i] = t, POLE
                cos_inc[i] = abs(nx * d0 + ny * d1)
            return
        if disc < 0:
            return
