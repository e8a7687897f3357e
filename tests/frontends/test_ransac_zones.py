"""The zone-plane fit of `ransac_ground` is pinned: on a seeded scene its planes (to 1e-9, below
which numba's releases differ in the last bits) and the filter's mask hash to fixed digests, so a
change to the compiled code must give the same planes and the same mask."""

from __future__ import annotations

import hashlib

import numpy as np

from frontends.builtin.ransac_zones import zone_order, zone_planes
from frontends.registry import get_filter
from slam.io.records import Scan

PLANES_SHA256 = "05ae1db6b72d0fead7d7cd76f08dbf6b5f7ddf64ba8425ef0b371f3285975779"
KEEP_SHA256 = "fc8e120208b34df1ef02b1a860ea25dd16fb8508b4930db610020beb89743f42"


def rough_ground(seed: int = 0) -> np.ndarray:
    """Sloped, wavy, noisy ground out to 45 m with one sector nearly empty beyond 20 m (its zones
    too sparse for a plane of their own), and boxes standing on it."""
    rng = np.random.default_rng(seed)
    r, a = rng.uniform(1.0, 45.0, 30000), rng.uniform(-np.pi, np.pi, 30000)
    x, y = r * np.cos(a), r * np.sin(a)
    z = -1.0 + 0.04 * x - 0.02 * y + 0.15 * np.sin(r / 4) + rng.normal(0, 0.02, r.size)
    seen = (r <= 20) | (a <= 2.0) | (rng.uniform(size=r.size) < 0.01)
    bx, by = rng.uniform(-30, 30, 3000), rng.uniform(-30, 30, 3000)
    boxes = np.c_[bx, by, -1.0 + 0.04 * bx - 0.02 * by + rng.uniform(0.3, 2.5, bx.size)]
    return np.vstack([np.c_[x, y, z][seen], boxes])


def sha256(values: np.ndarray) -> str:
    return hashlib.sha256(np.ascontiguousarray(values).tobytes()).hexdigest()


def test_zone_planes_are_pinned_to_a_nanometre() -> None:
    p = rough_ground()
    zone, order, starts = zone_order(p, np.array([0.0, 5.0, 10.0, 20.0, 40.0]), 8)
    planes = zone_planes(p, order, starts, 0.7, 0.1, np.cos(np.deg2rad(15)), 0.999, 256, 400, 30, 0)
    assert np.isnan(planes[:, 0]).sum() == 1  # the sparse sector's outer zone has no plane
    assert sha256(np.round(planes, 9)) == PLANES_SHA256


def test_ransac_ground_mask_is_pinned_bit_for_bit() -> None:
    keep = get_filter("ransac_ground")(Scan(0.0, rough_ground()))
    assert sha256(np.packbits(keep)) == KEEP_SHA256
