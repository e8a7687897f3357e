"""Cast LiDAR rays into the park: nearest hit distance, its class and the incidence cosine.

Everything is vectorized over rays; each structure narrows the rays it tests first (its band in y,
the rays not already stopped closer), so a 64×1024 sweep costs a few tens of milliseconds.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from slam.sim.movers import (
    MAST_BACK,
    MAST_RADIUS,
    MAST_TOP,
    VEHICLE_SIZE,
    WALKER_HEIGHT,
    WALKER_RADIUS,
)
from slam.sim.scene import (
    DYNAMIC,
    FENCE,
    GROUND,
    NONE,
    VEGETATION,
    Scene,
)
from slam.sim.table_hits import TableGeometry, panel_cosines, table_hits

_EPS = 1e-9


@dataclass
class Hits:
    t: np.ndarray  # distance along the ray (inf: no return)
    cls: np.ndarray  # class index (scene.CLASS_NAMES)
    cos_inc: np.ndarray  # |cos| of the incidence angle

    def take(self, idx: np.ndarray, t: np.ndarray, cls: int, cos_inc: np.ndarray) -> None:
        closer = t < self.t[idx]
        idx = idx[closer]
        self.t[idx] = t[closer]
        self.cls[idx] = cls
        self.cos_inc[idx] = np.broadcast_to(cos_inc, closer.shape)[closer]


def cast(
    scene: Scene,
    origins: np.ndarray,
    origin_of: np.ndarray,
    D: np.ndarray,
    time: float,
    rng: np.random.Generator,
    max_range: float,
    origin_times: np.ndarray | None = None,
) -> Hits:
    """Nearest hit of each ray: unit directions D (M, 3) from `origins[origin_of]`.

    Rays share few origins (one per LiDAR column), so terrain under the origins is evaluated once.
    The vegetation sways as at `time`; the movers stand where they are at each origin's time
    (`origin_times`, default `time`).
    """
    m = D.shape[0]
    O = origins[origin_of]
    hits = Hits(np.full(m, np.inf), np.full(m, NONE, np.uint8), np.zeros(m))
    h0, g0 = scene.height_and_gradient(origins[:, :2], rough=False)
    ground_at_origin = h0[origin_of]
    _ground(scene, O, D, hits, max_range, ground_at_origin, g0[origin_of])
    # Each ray can only meet the rows its path crosses before the ground stops it or it climbs above
    # the highest panel edge.
    park = scene.config.park
    climb = np.where(
        D[:, 2] > _EPS, (scene.panel_top - O[:, 2]) / np.maximum(D[:, 2], _EPS), np.inf
    )
    reach = np.minimum(np.minimum(hits.t, climb), max_range)
    y_end = O[:, 1] + reach * D[:, 1]
    half = (scene.rows[0].y_high - scene.rows[0].y_low) / 2
    first_row = np.ceil(
        (np.minimum(O[:, 1], y_end) - half - scene.rows[0].y) / park.row_spacing - 1e-9
    )
    last_row = np.floor(
        (np.maximum(O[:, 1], y_end) + half - scene.rows[0].y) / park.row_spacing + 1e-9
    )
    centre_y = float(np.mean(origins[:, 1]))
    order = np.array(sorted(range(len(scene.rows)), key=lambda i: abs(scene.rows[i].y - centre_y)))
    panel_row, panel_table = table_hits(
        TableGeometry.of(scene), O, D, hits.t, hits.cls, hits.cos_inc, first_row, last_row, order
    )
    panel_cosines(scene, D, hits.cls, hits.cos_inc, panel_row, panel_table)
    if scene.config.park.fence:
        _fence(scene, O, D, hits, rng)
    if scene.movers:
        times = np.full(len(origins), time) if origin_times is None else origin_times
        _movers(scene, O, D, hits, origin_of, times)
    if scene.veg_height > 0:
        _vegetation(
            scene,
            O,
            D,
            hits,
            time,
            rng,
            max_range,
            ground_at_origin,
            scene.canopy(origins[:, :2], time)[origin_of],
        )
    hits.t[hits.t > max_range] = np.inf
    hits.cls[~np.isfinite(hits.t)] = NONE
    return hits


def _ground(
    scene: Scene,
    O: np.ndarray,
    D: np.ndarray,
    hits: Hits,
    max_range: float,
    h0: np.ndarray,
    g0: np.ndarray,
) -> None:
    """Newton's method on z(t) - h(x(t), y(t)) over the smooth terrain, started from the tangent
    plane under the origin; then the small-scale roughness by chord steps (the smooth slope as
    derivative, steps clipped), which stay stable for grazing rays where Newton on the rough
    surface would jump between bumps. Rays whose rough hit does not settle keep the smooth one."""
    drop = np.einsum("ij,ij->i", g0, D[:, :2]) - D[:, 2]  # how fast the ray nears the tangent plane
    down = np.flatnonzero(drop > 1e-4)
    o, d = O[down], D[down]
    t = np.minimum((o[:, 2] - h0[down]) / drop[down], max_range)
    for _ in range(3):
        h, grad = scene.height_and_gradient(o[:, :2] + t[:, None] * d[:, :2], rough=False)
        f = o[:, 2] + t * d[:, 2] - h
        df = d[:, 2] - np.einsum("ij,ij->i", grad, d[:, :2])
        t = t - f / np.where(np.abs(df) > _EPS, df, -_EPS)
    h, grad = scene.height_and_gradient(o[:, :2] + t[:, None] * d[:, :2], rough=False)
    ok = (np.abs(o[:, 2] + t * d[:, 2] - h) < 1e-3) & (t > 0) & (t <= max_range)
    down, o, d, t, grad = down[ok], o[ok], d[ok], t[ok], grad[ok]
    slope = np.minimum(d[:, 2] - np.einsum("ij,ij->i", grad, d[:, :2]), -1e-3)  # < 0: descending
    if scene.has_roughness:
        # Over the short way (at most 1.5 m) the roughness moves a hit, the smooth terrain is linear.
        h_smooth, along = h[ok], np.einsum("ij,ij->i", grad, d[:, :2])
        rough_t = t.copy()
        for step in range(4):  # the roughness' gradient counts only at the last step
            r_height, r_grad = scene.roughness(o[:, :2] + rough_t[:, None] * d[:, :2], step == 3)
            f = o[:, 2] + rough_t * d[:, 2] - (h_smooth + along * (rough_t - t)) - r_height
            if step < 3:
                rough_t = rough_t - np.clip(f / slope, -0.5, 0.5)
        settled = np.abs(f) < 5e-3
        t = np.where(settled, rough_t, t)
        grad = grad + np.where(settled[:, None], r_grad, 0.0)
    normal = np.c_[-grad, np.ones(len(grad))]
    normal /= np.linalg.norm(normal, axis=1, keepdims=True)
    cos_inc = np.abs(np.einsum("ij,ij->i", normal, d))
    keep = (t > 0) & (t <= max_range)
    hits.take(down[keep], t[keep], GROUND, cos_inc[keep])


def _fence(
    scene: Scene, O: np.ndarray, D: np.ndarray, hits: Hits, rng: np.random.Generator
) -> None:
    """A porous chain-link fence: a ray that reaches it returns with probability 0.35."""
    park = scene.config.park
    m = park.fence_margin
    x0, x1 = scene.x_min - m, scene.x_max + m
    y0, y1 = scene.y_min - m, scene.y_max + m
    for axis, value in ((0, x0), (0, x1), (1, y0), (1, y1)):
        dd = np.where(np.abs(D[:, axis]) > _EPS, D[:, axis], _EPS)
        t = (value - O[:, axis]) / dd
        idx = np.flatnonzero((t > 0) & (t < hits.t))
        t = t[idx]
        p = O[idx] + t[:, None] * D[idx]
        other = 1 - axis
        lo, hi = (y0, y1) if axis == 0 else (x0, x1)
        z_rel = p[:, 2] - scene.height(p[:, :2], rough=False)
        ok = (p[:, other] >= lo) & (p[:, other] <= hi) & (z_rel >= 0) & (z_rel <= park.fence_height)
        ok &= rng.random(t.size) < 0.35
        hits.take(idx[ok], t[ok], FENCE, np.abs(dd[idx[ok]]))


def _movers(
    scene: Scene,
    O: np.ndarray,
    D: np.ndarray,
    hits: Hits,
    origin_of: np.ndarray,
    times: np.ndarray,
) -> None:
    """Walkers (upright cylinders) and vehicles (boxes with a mast), each where it is when the
    ray's column fires, standing on the smooth ground. Only the rays that pass within a mover's
    bounding circle before their current hit are tested against its shape."""
    a = np.maximum(D[:, 0] ** 2 + D[:, 1] ** 2, _EPS)
    length, width, _ = VEHICLE_SIZE
    for mover in scene.movers:
        xy, heading = mover.pose(times)
        ground = scene.height(xy, rough=False)
        walker = mover.kind == "walker"
        bound = WALKER_RADIUS if walker else float(np.hypot(length, width)) / 2
        centre = xy[origin_of]
        rel = centre - O[:, :2]
        b = np.einsum("ij,ij->i", rel, D[:, :2])
        c = np.einsum("ij,ij->i", rel, rel) - bound**2
        disc = b * b - a * c
        root = np.sqrt(np.maximum(disc, 0))
        near = np.flatnonzero((disc > 0) & (b + root > 0) & (b - root < a * hits.t))
        if near.size == 0:
            continue
        o, d, k = O[near], D[near], origin_of[near]
        z0 = ground[k]
        if walker:
            t, cos_inc = _upright_cylinder(o, d, xy[k], z0, z0 + WALKER_HEIGHT, WALKER_RADIUS)
        else:
            t, cos_inc = _box(o, d, xy[k], heading[k], z0, VEHICLE_SIZE)
            back = np.c_[np.cos(heading[k]), np.sin(heading[k])] * MAST_BACK
            t_mast, cos_mast = _upright_cylinder(
                o, d, xy[k] - back, z0 + VEHICLE_SIZE[2], z0 + MAST_TOP, MAST_RADIUS
            )
            mast = t_mast < t
            t, cos_inc = np.where(mast, t_mast, t), np.where(mast, cos_mast, cos_inc)
        ok = np.isfinite(t)
        hits.take(near[ok], t[ok], DYNAMIC, cos_inc[ok])


def _upright_cylinder(
    O: np.ndarray, D: np.ndarray, centre: np.ndarray, z0: np.ndarray, z1: np.ndarray, r: float
) -> tuple[np.ndarray, np.ndarray]:
    """Entry distance (inf: missed) and incidence cosine of each ray into a vertical cylinder
    between heights z0 and z1: through its side or its top."""
    a = np.maximum(D[:, 0] ** 2 + D[:, 1] ** 2, _EPS)
    rel = O[:, :2] - centre
    b = np.einsum("ij,ij->i", rel, D[:, :2])
    disc = b * b - a * (np.einsum("ij,ij->i", rel, rel) - r * r)
    t_side = (-b - np.sqrt(np.maximum(disc, 0))) / a
    z_side = O[:, 2] + t_side * D[:, 2]
    side = (disc >= 0) & (t_side > 0) & (z_side >= z0) & (z_side <= z1)
    radial = (rel + t_side[:, None] * D[:, :2]) / r
    cos_side = np.abs(np.einsum("ij,ij->i", radial, D[:, :2]))
    dz = np.where(D[:, 2] < -_EPS, D[:, 2], -_EPS)
    t_top = (z1 - O[:, 2]) / dz
    on_top = rel + t_top[:, None] * D[:, :2]
    top = (D[:, 2] < -_EPS) & (t_top > 0) & (np.einsum("ij,ij->i", on_top, on_top) <= r * r) & ~side
    t = np.where(side, t_side, np.where(top, t_top, np.inf))
    return t, np.where(side, cos_side, np.abs(D[:, 2]))


def _box(
    O: np.ndarray,
    D: np.ndarray,
    centre: np.ndarray,
    heading: np.ndarray,
    z0: np.ndarray,
    size: tuple[float, float, float],
) -> tuple[np.ndarray, np.ndarray]:
    """Entry distance (inf: missed) and incidence cosine of each ray into a box standing at z0,
    `size` = length along `heading`, width, height (slabs in the box's frame)."""
    c, s = np.cos(heading), np.sin(heading)
    rel = O[:, :2] - centre
    o = np.c_[c * rel[:, 0] + s * rel[:, 1], -s * rel[:, 0] + c * rel[:, 1], O[:, 2] - z0]
    d = np.c_[c * D[:, 0] + s * D[:, 1], -s * D[:, 0] + c * D[:, 1], D[:, 2]]
    lo = np.array([-size[0] / 2, -size[1] / 2, 0.0])
    hi = np.array([size[0] / 2, size[1] / 2, size[2]])
    dd = np.where(np.abs(d) > _EPS, d, _EPS)
    t1, t2 = (lo - o) / dd, (hi - o) / dd
    near_face = np.minimum(t1, t2)
    t_in = near_face.max(axis=1)
    t_out = np.maximum(t1, t2).min(axis=1)
    hit = (t_in > 0) & (t_in <= t_out)
    face = near_face.argmax(axis=1)
    cos_inc = np.abs(d[np.arange(len(d)), face])
    return np.where(hit, t_in, np.inf), cos_inc


def _vegetation(
    scene: Scene,
    O: np.ndarray,
    D: np.ndarray,
    hits: Hits,
    time: float,
    rng: np.random.Generator,
    max_range: float,
    ground0: np.ndarray,
    hv0: np.ndarray,
) -> None:
    """Vegetation as a porous layer (Beer-Lambert), densest at the ground and thinning upwards.

    Along each ray the height above ground and the canopy height are taken as linear in the distance
    (between the sensor and the ray's end); the optical depth is integrated over four pieces of the
    part inside the canopy, and an exponential draw decides where (or whether) the ray stops.
    """
    end = np.minimum(hits.t, max_range)
    a0 = O[:, 2] - ground0
    inside0 = a0 <= hv0
    # Height above ground at the ray's end: 0 on the ground; elsewhere only where it may be low.
    tallest = scene.veg_height * (1 + scene.config.vegetation.sway)
    z_end = O[:, 2] + end * D[:, 2]
    near = np.flatnonzero((hits.cls != GROUND) & (z_end < np.max(ground0) + tallest + 1.0))
    a1 = np.full(end.size, np.inf)
    a1[hits.cls == GROUND] = 0.0
    a1[near] = z_end[near] - scene.height(O[near, :2] + end[near, None] * D[near, :2], rough=False)
    cand = np.flatnonzero(inside0 | (a1 <= tallest))
    if cand.size == 0:
        return
    p_end = O[cand, :2] + end[cand, None] * D[cand, :2]
    hv1 = scene.canopy(p_end, time)
    a0c, a1c, hv0c, e = a0[cand], a1[cand], hv0[cand], end[cand]
    # inside where 0 <= a(t) <= hv(t); a - hv is linear in t
    g0, g1 = a0c - hv0c, a1c - hv1
    in0, in1 = g0 <= 0, g1 <= 0
    t_cross = e * g0 / np.where(np.abs(g0 - g1) > _EPS, g0 - g1, _EPS)
    t_in = np.where(in0, 0.0, t_cross)
    t_out = np.where(in1, e, t_cross)
    keep = np.flatnonzero((in0 | in1) & (t_out > t_in))
    cand, t_in, t_out, e = cand[keep], t_in[keep], t_out[keep], e[keep]
    a0c, a1c, hv0c, hv1c = a0c[keep], a1c[keep], hv0c[keep], hv1[keep]
    o, d = O[cand], D[cand]
    need = rng.exponential(1.0, cand.size)  # optical depth at which the ray stops
    stop = np.full(cand.size, np.inf)
    pieces = 4
    length = (t_out - t_in) / pieces
    for j in range(pieces):
        tm = t_in + (j + 0.5) * length
        frac = tm / np.maximum(e, _EPS)
        rel = np.clip(
            (a0c + (a1c - a0c) * frac) / np.maximum(hv0c + (hv1c - hv0c) * frac, 1e-3), 0, 1
        )
        rho = scene.density(o[:, :2] + tm[:, None] * d[:, :2]) * (1 - rel) ** 1.5
        tau = rho * length
        inside = np.isinf(stop) & (tau >= need)
        stop[inside] = t_in[inside] + j * length[inside] + need[inside] / rho[inside]
        need = need - tau
    ok = np.isfinite(stop)
    hits.take(cand[ok], stop[ok], VEGETATION, rng.uniform(0.3, 1.0, ok.sum()))
