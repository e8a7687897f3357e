"""Moving things leave the submaps: a box moving through a static room is seen through once it
has passed, the room is not, and a porous curtain that half the rays pass stays."""

from __future__ import annotations

import numpy as np

from slam.config.graph import SubmapAdvanced
from slam.graph.submaps import SubmapBuilder

STATIC, MOVER, CURTAIN = 0.0, 1.0, 2.0
ROOM = (np.array([-6.0, -6.0, 0.0]), np.array([26.0, 6.0, 4.0]))  # the sensor inside it
CURTAIN_Y, CURTAIN_TOP = 3.0, 1.5  # a porous layer along the room, up to 1.5 m
MOVER_SIZE = 0.4
GONE = np.array([6.0, 50.0, 0.9])  # the mover once it has left the room


def rays(beams: int = 64, columns: int = 512) -> np.ndarray:
    elevation = np.deg2rad(np.linspace(16.6, -16.6, beams))[:, None]
    azimuth = np.linspace(-np.pi, np.pi, columns, endpoint=False)[None, :]
    return np.stack(
        np.broadcast_arrays(
            np.cos(elevation) * np.cos(azimuth),
            np.cos(elevation) * np.sin(azimuth),
            np.sin(elevation),
        ),
        axis=-1,
    ).reshape(-1, 3)


def box_entry(origin: np.ndarray, d: np.ndarray, low: np.ndarray, high: np.ndarray) -> np.ndarray:
    """Distance along each ray to where it enters the box (inf where it misses)."""
    with np.errstate(divide="ignore", invalid="ignore"):
        t1, t2 = (low - origin) / d, (high - origin) / d
    near = np.nanmax(np.minimum(t1, t2), axis=1)
    far = np.nanmin(np.maximum(t1, t2), axis=1)
    return np.where((far >= near) & (near > 0), near, np.inf)


def sweep(origin: np.ndarray, mover: np.ndarray, rng: np.random.Generator):
    """One scan from `origin` (sensor axes = world axes): points in the sensor frame, labels."""
    d = rays()
    with np.errstate(divide="ignore", invalid="ignore"):
        t1, t2 = (ROOM[0] - origin) / d, (ROOM[1] - origin) / d
    walls = np.nanmin(np.maximum(t1, t2), axis=1)  # leaving the room from inside
    half = MOVER_SIZE / 2
    box = box_entry(origin, d, mover - half, mover + half)
    with np.errstate(divide="ignore", invalid="ignore"):
        t = (CURTAIN_Y - origin[1]) / d[:, 1]
        at = origin + t[:, None] * d
    on_curtain = (t > 0) & (at[:, 2] >= 0) & (at[:, 2] <= CURTAIN_TOP)
    curtain = np.where(on_curtain & (rng.random(len(d)) < 0.5), t, np.inf)  # half pass through
    ranges = np.stack([walls, box, curtain], axis=1)
    nearest = np.argmin(ranges, axis=1)
    r = ranges[np.arange(len(d)), nearest]
    labels = np.array([STATIC, MOVER, CURTAIN])[nearest]
    points = d * r[:, None] + rng.normal(0, 0.01, (len(d), 3))
    return points, labels


def test_a_moving_box_is_dropped_the_room_and_a_porous_curtain_kept() -> None:
    rng = np.random.default_rng(3)
    counts = {}
    for remove in (True, False):
        builder = SubmapBuilder(SubmapAdvanced(distance=6.0, voxel_size=0.1, remove_moving=remove))
        for i in range(150):  # 15 s at 10 Hz, the sensor at 1 m/s along x, 1 m up
            pose = np.eye(4)
            pose[:3, 3] = (0.1 * i, 0.0, 1.0)
            # across the room at 1.2 m/s, up to 0.3 m before the curtain, then out of the room
            mover = np.array([6.0, -5.0 + 0.12 * i, 0.9]) if i < 63 else GONE
            points, labels = sweep(pose[:3, 3], mover, rng)
            builder.add(i, pose, points, labels)
        labels = np.concatenate([s.intensity for s in builder.finish()])
        counts[remove] = {c: int(np.sum(labels == c)) for c in (STATIC, MOVER, CURTAIN)}
    on, off = counts[True], counts[False]
    assert off[MOVER] > 200  # the box leaves a trail of voxels without the test
    assert on[MOVER] <= 0.05 * off[MOVER]
    assert on[STATIC] >= 0.99 * off[STATIC]
    assert on[CURTAIN] >= 0.95 * off[CURTAIN]
