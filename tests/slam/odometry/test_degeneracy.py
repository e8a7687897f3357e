"""Degeneracy: the Hessian moved into the sensor's frame, the odometry information it shapes,
and a corridor seen by the Gaussian map flagged along its own axis while a box is not."""

from __future__ import annotations

import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from slam.config.odometry import OdometryAdvanced, OdometryConfig
from slam.io.records import Scan
from slam.odometry.degeneracy import (
    adjoint,
    degeneracy_summary,
    degeneracy_weighted_information,
    local_hessian,
    per_point,
)
from slam.odometry.gaussian_map import GaussianMap
from slam.odometry.registration import Odometry
from tests.slam.odometry.test_gaussian_map import box_scene, corridor, moved

SIGMAS = np.array([1.5e-4] * 3 + [2e-3] * 3)
# per point, fixed beforehand (not from the measures it judges): a 60 m corridor's own axis is
# held only by its voxels' extent, ~1e-4; a box's weakest direction by an end wall, ~1e-3
CORRIDOR_THRESHOLD = 3e-4


def _exp(xi: np.ndarray) -> np.ndarray:
    """SE(3) exponential to first order in the translation coupling (small steps only)."""
    out = np.eye(4)
    out[:3, :3] = Rotation.from_rotvec(xi[:3]).as_matrix()
    out[:3, 3] = xi[3:]
    return out


def test_adjoint_maps_a_right_perturbation_to_the_left() -> None:
    pose = np.eye(4)
    pose[:3, :3] = Rotation.from_rotvec([0.1, -0.3, 1.2]).as_matrix()
    pose[:3, 3] = [40.0, -7.0, 2.0]
    xi = np.array([1e-6, -2e-6, 3e-6, 1e-6, 2e-6, -1e-6])
    right = pose @ _exp(xi)
    left = _exp(adjoint(pose) @ xi) @ pose
    assert np.allclose(right, left, atol=1e-9)
    wrong = _exp(xi) @ pose  # ignoring the adjoint is off by the pose's lever
    assert not np.allclose(right, wrong, atol=1e-9)


def test_local_hessian_gives_the_same_cost_for_the_same_motion() -> None:
    rng = np.random.default_rng(3)
    a = rng.normal(size=(6, 6))
    map_hessian = a @ a.T
    pose = np.eye(4)
    pose[:3, :3] = Rotation.from_rotvec([0.0, 0.2, -0.7]).as_matrix()
    pose[:3, 3] = [12.0, 3.0, -1.0]
    xi = rng.normal(size=6)
    left = adjoint(pose) @ xi
    assert xi @ local_hessian(map_hessian, pose) @ xi == pytest.approx(left @ map_hessian @ left)


def test_a_well_constrained_scan_keeps_the_calibrated_sigmas() -> None:
    hessian = np.diag(100.0 / SIGMAS**2)  # 100x firmer than the sigmas everywhere
    information, measure = degeneracy_weighted_information(hessian, SIGMAS, 10.0, 0.01)
    assert np.allclose(information, np.diag(1 / SIGMAS**2))
    assert measure.smallest == pytest.approx(100.0)
    assert measure.weakest_weight == 1.0


def test_a_weak_direction_is_down_weighted_and_reported() -> None:
    whitened = np.diag([100.0, 100, 100, 0.5, 100, 100])  # x barely constrained
    hessian = whitened / SIGMAS[:, None] / SIGMAS[None, :]
    information, measure = degeneracy_weighted_information(hessian, SIGMAS, 10.0, 0.01)
    assert information[3, 3] == pytest.approx(0.05 / SIGMAS[3] ** 2)  # weight 0.5 / 10
    assert information[4, 4] == pytest.approx(1 / SIGMAS[4] ** 2)
    assert abs(measure.direction[3]) == pytest.approx(1.0)
    assert measure.smallest == pytest.approx(0.5)
    floor, _ = degeneracy_weighted_information(hessian * 1e-6, SIGMAS, 10.0, 0.01)
    assert floor[3, 3] == pytest.approx(0.01 / SIGMAS[3] ** 2)  # never below min_weight


def _measure(scene, truth_offset):
    gmap = GaussianMap(voxel=0.5)
    gmap.insert(scene(), np.zeros(3))
    scan, pose = moved(scene()[::3], [0.0, 0.0, 0.01], truth_offset)
    result = gmap.align(scan, pose, iterations=3)
    hessian = local_hessian(per_point(result.information, result.used), result.pose)
    # rotation sigma for a scene of metres (the calibrated 1.5e-4 rad suits ranges of tens)
    sigmas = np.array([1e-3] * 3 + [2e-3] * 3)
    return degeneracy_weighted_information(hessian, sigmas, CORRIDOR_THRESHOLD, 0.01)[1]


def test_a_corridor_is_flagged_along_its_axis_and_a_box_is_not() -> None:
    tube = _measure(corridor, [0.5, 0.0, 0.0])
    box = _measure(box_scene, [0.5, 0.0, 0.0])
    assert np.argmax(np.abs(tube.direction)) == 3  # x translation, along the corridor
    assert np.argmax(np.abs(box.direction)) == 3  # the box is weakest along x too, but far firmer
    assert tube.smallest < 0.1 * box.smallest
    assert tube.weakest_weight < 1.0 and box.weakest_weight == 1.0
    summary = degeneracy_summary([None, tube, box], threshold=CORRIDOR_THRESHOLD)
    assert summary["degenerate_scans"] == 1
    assert summary["degenerate_axis_counts"] == {"x": 1}
    assert summary["per_scan"]["smallest_eigenvalue"][0] is None


def _odometry_degeneracy(scene: np.ndarray, refine_points: int) -> tuple[float, int]:
    """The odometry's second scan of `scene` (standing still) through the back end's weighting:
    its smallest whitened eigenvalue and how many directions fall below the threshold."""
    config = OdometryConfig(
        deskew=False, advanced=OdometryAdvanced(refine_points=refine_points, refine_sample=0.05)
    )
    odometry = Odometry(config)
    odometry.register(Scan(0.0, scene))
    hessian = odometry.register(Scan(0.1, scene)).hessian
    assert hessian is not None
    sigmas = np.array([1e-3] * 3 + [2e-3] * 3)
    whitened = np.linalg.eigvalsh(sigmas[:, None] * hessian * sigmas[None, :])
    return float(whitened[0]), int((whitened < config.advanced.degeneracy_threshold).sum())


def test_the_sample_count_does_not_change_what_is_degenerate() -> None:
    """A sum over points grows with refine_points; a fixed threshold on it would call a
    direction degenerate with 2000 points and firm with 8000."""
    scene = corridor(np.random.default_rng(11))
    scene = scene[np.abs(scene[:, 0]) < 6.0]  # 12 m: the map keeps every voxel at 4 x 2000
    few, few_below = _odometry_degeneracy(scene, 2000)
    many, many_below = _odometry_degeneracy(scene, 8000)
    assert many == pytest.approx(few, rel=0.3)
    assert few_below == many_below
