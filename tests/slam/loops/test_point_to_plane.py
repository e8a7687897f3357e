"""Point-to-plane ICP on a shared k-d tree: it lands where Open3D's ICP lands, recovers a known
offset, and leaves the start alone where nothing pairs."""

from __future__ import annotations

import numpy as np
import open3d as o3d
import pytest
from scipy.spatial import cKDTree
from scipy.spatial.transform import Rotation

from slam.geometry.nearest_grid import NearestGrid
from slam.loops.point_to_plane import point_to_plane_icp


def _scene(rng: np.random.Generator) -> tuple[np.ndarray, np.ndarray]:
    """A ground, two walls at an angle and a post: every direction constrained. Points, normals."""
    n = 3000
    ground = np.column_stack([rng.uniform(-10, 10, (n, 2)), np.zeros(n)])
    wall = np.column_stack([rng.uniform(-10, 10, n), np.full(n, 6.0), rng.uniform(0, 3, n)])
    angle = np.radians(60.0)
    along, up = rng.uniform(0, 8, n), rng.uniform(0, 3, n)
    slanted = np.column_stack([-8 + along * np.cos(angle), along * np.sin(angle) - 6, up])
    theta, height = rng.uniform(0, 2 * np.pi, n), rng.uniform(0, 2.5, n)
    post = np.column_stack([3 + 0.3 * np.cos(theta), -2 + 0.3 * np.sin(theta), height])
    normals = np.vstack(
        [
            np.tile([0.0, 0.0, 1.0], (n, 1)),
            np.tile([0.0, 1.0, 0.0], (n, 1)),
            np.tile([np.sin(angle), -np.cos(angle), 0.0], (n, 1)),
            np.column_stack([np.cos(theta), np.sin(theta), np.zeros(n)]),
        ]
    )
    return np.vstack([ground, wall, slanted, post]), normals


def _pose(rotvec: list[float], translation: list[float]) -> np.ndarray:
    pose = np.eye(4)
    pose[:3, :3] = Rotation.from_rotvec(rotvec).as_matrix()
    pose[:3, 3] = translation
    return pose


@pytest.fixture
def scene() -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """Target points and normals; a query cut from the target's points and moved by `truth`'s
    inverse, so that `truth` registers it."""
    rng = np.random.default_rng(3)
    points, normals = _scene(rng)
    truth = _pose([0.0, 0.0, 0.03], [0.25, -0.15, 0.05])
    chosen = points[rng.choice(len(points), 2000, replace=False)]
    query = (chosen - truth[:3, 3]) @ truth[:3, :3]
    return points, normals, query, truth


def test_it_recovers_a_known_offset(scene) -> None:
    points, normals, query, truth = scene
    found = point_to_plane_icp(query, cKDTree(points), normals, np.eye(4), 1.0, 30, 1e-6)
    assert np.linalg.norm(found[:3, 3] - truth[:3, 3]) < 1e-3
    angle = np.linalg.norm(Rotation.from_matrix(found[:3, :3].T @ truth[:3, :3]).as_rotvec())
    assert angle < 1e-4


@pytest.mark.parametrize("pairing", [cKDTree, lambda points: NearestGrid(points, 0.5)])
@pytest.mark.parametrize("iterations, convergence", [(30, 1e-5), (2, 1e-5), (30, 1.0)])
def test_it_lands_where_open3d_lands(scene, pairing, iterations: int, convergence: float) -> None:
    """The same pairing, step and stopping rule as Open3D's point-to-plane ICP, to the micron:
    after two steps, after one (a loose tolerance), and converged; on a k-d tree or a grid."""
    points, normals, query, _ = scene
    start = _pose([0.0, 0.01, -0.02], [0.1, 0.1, 0.0])
    target = o3d.geometry.PointCloud(o3d.utility.Vector3dVector(points))
    target.normals = o3d.utility.Vector3dVector(normals)
    theirs = o3d.pipelines.registration.registration_icp(
        o3d.geometry.PointCloud(o3d.utility.Vector3dVector(query)),
        target,
        0.5,
        start,
        o3d.pipelines.registration.TransformationEstimationPointToPlane(),
        o3d.pipelines.registration.ICPConvergenceCriteria(convergence, convergence, iterations),
    ).transformation
    ours = point_to_plane_icp(query, pairing(points), normals, start, 0.5, iterations, convergence)
    assert not np.allclose(ours, start)
    np.testing.assert_allclose(ours, theirs, atol=1e-6)


def test_a_start_where_nothing_pairs_is_returned_as_it_is(scene) -> None:
    points, normals, query, _ = scene
    far = _pose([0.0, 0.0, 0.0], [500.0, 0.0, 0.0])
    found = point_to_plane_icp(query, cKDTree(points), normals, far, 1.0, 30, 1e-5)
    np.testing.assert_array_equal(found, far)
