"""The voxel-Gaussian refinement on synthetic structure: a known offset is recovered, porous
clutter weighs little, a corridor leaves its own axis unconstrained, far voxels are dropped."""

from __future__ import annotations

import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from slam.geometry.so3 import so3_exp, so3_log
from slam.geometry.voxel_hash import first_in_voxel
from slam.odometry.gaussian_map import GaussianMap, MotionPrior, _normal_equations

RNG = np.random.default_rng(7)


def plane(
    n: int, origin, u, v, size_u: float, size_v: float, noise: float = 0.01, rng=RNG
) -> np.ndarray:
    a = rng.uniform(0, size_u, (n, 1))
    b = rng.uniform(0, size_v, (n, 1))
    normal = np.cross(u, v)
    return (
        np.asarray(origin)
        + a * np.asarray(u)
        + b * np.asarray(v)
        + rng.normal(0, noise, (n, 1)) * normal
    )


def box_scene() -> np.ndarray:
    """Ground, two walls along x, an end wall, and a few poles: every direction constrained."""
    parts = [
        plane(20000, (-10, -5, -1.5), (1, 0, 0), (0, 1, 0), 20, 10),
        plane(8000, (-10, -5, -1.5), (1, 0, 0), (0, 0, 1), 20, 3),
        plane(8000, (-10, 5, -1.5), (1, 0, 0), (0, 0, 1), 20, 3),
        plane(4000, (10, -5, -1.5), (0, 1, 0), (0, 0, 1), 10, 3),
    ]
    for x, y in ((-6, 2), (-2, -3), (3, 3), (6, -2)):
        h = RNG.uniform(-1.5, 1.5, (600, 1))
        a = RNG.uniform(0, 2 * np.pi, (600, 1))
        parts.append(np.c_[x + 0.05 * np.cos(a), y + 0.05 * np.sin(a), h])
    return np.concatenate(parts)


def corridor(rng=RNG) -> np.ndarray:
    """Ground and two long walls along x: nothing fixes the position along x."""
    return np.concatenate(
        [
            plane(20000, (-30, -3, -1.5), (1, 0, 0), (0, 1, 0), 60, 6, rng=rng),
            plane(8000, (-30, -3, -1.5), (1, 0, 0), (0, 0, 1), 60, 3, rng=rng),
            plane(8000, (-30, 3, -1.5), (1, 0, 0), (0, 0, 1), 60, 3, rng=rng),
        ]
    )


def moved(points: np.ndarray, rotvec, translation) -> tuple[np.ndarray, np.ndarray]:
    """The points as a sensor at pose T sees them, and T."""
    pose = np.eye(4)
    pose[:3, :3] = Rotation.from_rotvec(rotvec).as_matrix()
    pose[:3, 3] = translation
    local = (points - pose[:3, 3]) @ pose[:3, :3]
    return local, pose


def test_known_offset_is_recovered() -> None:
    world = box_scene()
    gmap = GaussianMap(voxel=0.5)
    gmap.insert(world, np.zeros(3))
    scan, truth = moved(box_scene(), [0.0, 0.0, 0.02], [0.12, -0.08, 0.03])
    sample = scan[first_in_voxel(scan, 0.25)]
    result = gmap.align(sample, np.eye(4), iterations=30)
    assert np.linalg.norm(result.pose[:3, 3] - truth[:3, 3]) < 0.01
    angle = Rotation.from_matrix(result.pose[:3, :3].T @ truth[:3, :3]).magnitude()
    assert np.degrees(angle) < 0.05
    assert result.used > 0.8 * sample.shape[0]


def test_porous_clutter_weighs_far_less_than_a_plane() -> None:
    gmap = GaussianMap(voxel=0.5)
    flat = plane(4000, (0, 0, 0), (1, 0, 0), (0, 1, 0), 2, 2, noise=0.01)
    fog = RNG.uniform([10, 10, 0], [12, 12, 2], (32000, 3))  # a cloud, like vegetation
    gmap.insert(np.concatenate([flat, fog]), np.zeros(3))
    at_plane = gmap.align(flat[:200] + [0, 0, 0.01], np.eye(4), iterations=1).information
    at_fog = gmap.align(fog[:200] + [0, 0, 0.01], np.eye(4), iterations=1).information
    assert at_plane[5, 5] > 20 * at_fog[5, 5]  # z information: the plane's normal


def test_corridor_leaves_its_axis_unconstrained() -> None:
    gmap = GaussianMap(voxel=0.5)
    gmap.insert(corridor(), np.zeros(3))
    info = gmap.align(corridor()[::4], np.eye(4), iterations=1).information
    translation = info[3:, 3:]
    w, v = np.linalg.eigh(translation)
    assert abs(v[0, 0]) > 0.95  # the weakest direction is x, along the corridor
    assert w[0] < 0.2 * w[1]  # only the voxels' own extent holds it


def test_motion_prior_holds_the_corridor_axis_and_yields_where_the_scan_is_firm() -> None:
    """In a corridor the scan cannot say where along x it is: without a prior the estimate
    stays wherever the guess put it; with one it goes to the predicted pose along x, while the
    walls and the ground, not a wrong prior, decide y and z. Far from the map origin too."""
    offset = np.array([500.0, -300.0, 20.0])  # a rotation perturbation moves the pose by w x t
    gmap = GaussianMap(voxel=0.5)
    gmap.insert(corridor() + offset, offset)
    scan, truth = moved(corridor() + offset, [0.0, 0.0, 0.0], offset + [0.0, 0.05, 0.02])
    sample = scan[first_in_voxel(scan, 0.25)]
    guess = truth.copy()
    guess[:3, 3] += [0.4, 0.0, 0.0]  # a slide along the corridor, as a degenerate step makes
    free = gmap.align(sample, guess, iterations=30)
    assert free.pose[0, 3] - truth[0, 3] > 0.2  # nothing pulls it back
    predicted = truth.copy()
    predicted[:3, 3] += [0.0, 0.03, -0.03]  # right along x, wrong across and up
    held = gmap.align(sample, guess, iterations=30, prior=MotionPrior(predicted, 0.0025, 0.005))
    np.testing.assert_allclose(held.pose[:3, 3], truth[:3, 3], atol=0.005)
    angle = Rotation.from_matrix(held.pose[:3, :3].T @ truth[:3, :3]).magnitude()
    assert np.degrees(angle) < 0.05
    assert held.information[3, 3] < 0.2 * held.information[5, 5]  # the scan's own information


def test_far_voxels_are_dropped_and_near_ones_kept() -> None:
    gmap = GaussianMap(voxel=0.5, radius=20.0, capacity=1 << 10)
    for step in range(60):  # drive 60 m along x, inserting a patch of ground under the sensor
        x = float(step)
        gmap.insert(plane(400, (x - 2, -2, -1.5), (1, 0, 0), (0, 1, 0), 4, 4), np.array([x, 0, 0]))
    centres = gmap.s1[: len(gmap)] / gmap.count[: len(gmap), None]
    # pruned at the 50th scan (x = 49) to 20 m; the patches then reach back to x = 48
    assert 49 - 20 - 0.5 < centres[:, 0].min() < 49 - 20 + 1.0  # not more, not less
    assert centres[:, 0].max() < 59 + 2 + 0.5
    near = plane(200, (57, -2, -1.5), (1, 0, 0), (0, 1, 0), 4, 4) + [0, 0, 0.02]
    result = gmap.align(near, np.eye(4), iterations=10)
    placed = near @ result.pose[:3, :3].T + result.pose[:3, 3]
    assert placed[:, 2].mean() == pytest.approx(-1.5, abs=0.005)  # back on the kept ground


def test_first_in_voxel_keeps_one_real_point_per_cell() -> None:
    points = RNG.uniform(0, 2, (5000, 3))
    keep = first_in_voxel(points, 0.5)
    assert len(keep) == 64
    cells = np.floor(points[keep] / 0.5).astype(int)
    assert len({tuple(c) for c in cells}) == 64
    assert np.all(np.diff(keep) > 0)


def test_rotation_exp_and_log_match_scipy() -> None:
    rng = np.random.default_rng(0)
    for scale in (1e-10, 1e-5, 0.1, 1.0):
        for w in rng.normal(0, scale, (50, 3)):
            if np.linalg.norm(w) > 3.0:
                continue
            np.testing.assert_allclose(so3_exp(w), Rotation.from_rotvec(w).as_matrix(), atol=1e-12)
            np.testing.assert_allclose(so3_log(Rotation.from_rotvec(w).as_matrix()), w, atol=1e-8)


def hedge_moved() -> tuple[GaussianMap, np.ndarray]:
    """A corridor mapped with its left wall; in the new scan that wall (a hedge) has swayed 3 cm
    to the left and is seen by few points, the right wall not at all: the scan pulls the pose
    weakly sideways, while the vehicle (at the origin, also the prediction) did not slide."""
    rng = np.random.default_rng(3)  # its own: other modules draw from RNG in any order
    gmap = GaussianMap(voxel=0.5)
    gmap.insert(corridor(rng), np.zeros(3))
    seen = np.concatenate(
        [
            plane(20000, (-30, -3, -1.5), (1, 0, 0), (0, 1, 0), 60, 6, rng=rng),
            plane(200, (-30, 3.03, -1.5), (1, 0, 0), (0, 0, 1), 60, 3, rng=rng),
        ]
    )
    return gmap, seen[first_in_voxel(seen, 0.25)]


def test_a_lateral_prior_holds_a_wheeled_vehicle_from_sliding() -> None:
    """Across its forward axis (map frame) the vehicle is held by the lateral sigma, along it by
    the translation sigma: a 1 mm lateral prior keeps the hedge's sideways pull to a fraction of
    what the isotropic 5 mm one lets through; an axis at 45 degrees holds less, one pointing
    sideways nothing more."""
    gmap, sample = hedge_moved()
    truth = np.eye(4)

    def slid(prior: MotionPrior) -> float:
        pose = gmap.align(sample, truth, iterations=30, prior=prior).pose
        return float(truth[1, 3] - pose[1, 3])  # towards the swayed hedge

    def lateral(*forward: float) -> float:
        return slid(
            MotionPrior(truth, 0.0025, 0.005, 0.001, np.array(forward) / np.linalg.norm(forward))
        )

    isotropic = slid(MotionPrior(truth, 0.0025, 0.005))
    assert isotropic > 0.01  # the hedge drags the pose by centimetres
    along_x, diagonal, along_y = (
        lateral(1.0, 0.0, 0.0),
        lateral(1.0, 1.0, 0.0),
        lateral(0.0, 1.0, 0.0),
    )
    assert 0 < along_x < 0.3 * isotropic
    assert along_x < diagonal
    assert along_y > 0.9 * isotropic


def test_the_lateral_weight_is_split_along_the_forward_axis() -> None:
    forward = np.array([0.6, 0.8, 0.0])
    weight = MotionPrior(np.eye(4), 0.002, 0.005, 0.001, forward).weight()
    np.testing.assert_allclose(weight[:3, :3], np.eye(3) / 0.002**2)
    np.testing.assert_allclose(forward @ weight[3:, 3:] @ forward, 0.005**-2)
    across = np.array([-0.8, 0.6, 0.0])
    np.testing.assert_allclose(across @ weight[3:, 3:] @ across, 0.001**-2)
    np.testing.assert_allclose(weight[5, 5], 0.001**-2)  # up is across too
    np.testing.assert_allclose(weight[:3, 3:], 0.0)


def reference_equations(gmap: GaussianMap, points: np.ndarray, pose: np.ndarray, c2: float):
    """The Gauss-Newton system in plain numpy: each point's voxel looked up by its index, the
    Jacobian [-[q]x, I] and the Cauchy weight written out."""
    filled = gmap.keys >= 0
    slot_of = dict(zip(gmap.keys[filled].tolist(), gmap.slots[filled].tolist(), strict=True))
    q = points @ pose[:3, :3].T + pose[:3, 3]
    ijk = np.floor(q * gmap.inv).astype(np.int64) + (1 << 20)
    keys = (ijk[:, 0] << 42) | (ijk[:, 1] << 21) | ijk[:, 2]
    h, g, used = np.zeros((6, 6)), np.zeros(6), 0
    for point, key in zip(q, keys.tolist(), strict=True):
        s = slot_of.get(key)
        if s is None or gmap.count[s] < gmap.min_points:
            continue
        r = point - gmap.mean[s]
        info = gmap.info[s]
        w = 1.0 / (1.0 + r @ info @ r / c2)
        x, y, z = point
        skew = np.array([[0.0, -z, y], [z, 0.0, -x], [-y, x, 0.0]])
        jacobian = np.hstack([-skew, np.eye(3)])
        h += w * jacobian.T @ info @ jacobian
        g += w * jacobian.T @ info @ r
        used += 1
    return h, g, used


def test_normal_equations_match_a_numpy_reference_as_the_points_cross_voxels() -> None:
    rng = np.random.default_rng(11)
    gmap = GaussianMap(voxel=0.5)
    scene = box_scene()
    gmap.insert(scene, np.zeros(3))
    points = scene[::15] + rng.normal(0, 0.05, (len(scene[::15]), 3))
    seen = np.full((len(points), 2), -1, np.int64)
    for rotvec, shift in (((0, 0, 0), (0, 0, 0)), ((0.01, -0.02, 0.05), (0.2, -0.1, 0.05))):
        pose = np.eye(4)
        pose[:3, :3] = Rotation.from_rotvec(rotvec).as_matrix()
        pose[:3, 3] = shift
        h, g, used = _normal_equations(
            points, np.ascontiguousarray(pose[:3, :3]), pose[:3, 3].copy(), gmap.keys,
            gmap.slots, gmap.count, gmap.mean, gmap.info, gmap.inv, gmap.min_points, 9.0, seen,
        )  # fmt: skip
        h_ref, g_ref, used_ref = reference_equations(gmap, points, pose, 9.0)
        assert used == used_ref > 2000
        np.testing.assert_allclose(h, h_ref, rtol=1e-9, atol=1e-9 * np.abs(h_ref).max())
        np.testing.assert_allclose(g, g_ref, rtol=1e-9, atol=1e-9 * np.abs(g_ref).max())


def test_a_prune_in_the_same_table_leaves_no_trace_of_the_dropped_voxels() -> None:
    gmap = GaussianMap(voxel=0.5, radius=5.0, capacity=1 << 12)
    here, there = np.array([0.1, 0.1, 0.1]), np.array([100.1, 0.1, 0.1])
    cluster = RNG.uniform(-0.05, 0.05, (7, 3))
    for _ in range(49):
        gmap.insert(here + cluster, here)
    gmap.insert(there + cluster, there)  # the 50th scan: pruned to 5 m of `there`
    assert len(gmap) == 1 and gmap.count.shape[0] == 1 << 12  # one voxel left, same table
    gmap.insert(here + cluster[:3], here)  # the dropped voxel again, from nothing
    assert len(gmap) == 2
    assert gmap.count[:2].tolist() == [7.0, 3.0]
    np.testing.assert_allclose(gmap.s1[1], (here + cluster[:3]).sum(axis=0))
    np.testing.assert_allclose(gmap.s1[0], (there + cluster).sum(axis=0))
