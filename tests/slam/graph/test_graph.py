"""Graph algebra on small synthetic cases: a square loop with GNSS, a wrong fix under the robust
kernel, the lever arm, and fixes between nodes."""

from __future__ import annotations

import gc
import weakref

import gtsam
import numpy as np
import pytest
from gtsam.symbol_shorthand import X
from scipy.spatial.transform import Rotation

from slam.config import GnssConfig, GraphConfig
from slam.config.gnss import GnssAdvanced
from slam.gnss.factor import gnss_factor, gnss_noise
from slam.gnss.fixes import GnssMeasurement
from slam.graph.pose_graph import PoseGraph


def pose(x: float, y: float, z: float = 0.0, yaw: float = 0.0) -> np.ndarray:
    out = np.eye(4)
    out[:3, :3] = Rotation.from_euler("z", yaw).as_matrix()
    out[:3, 3] = (x, y, z)
    return out


def square(step: float = 1.0, side: int = 10) -> np.ndarray:
    """A 10 m square driven counter-clockwise, one node per metre, heading along the path."""
    poses, x, y = [], 0.0, 0.0
    for leg in range(4):
        yaw = leg * np.pi / 2
        for _ in range(side):
            poses.append(pose(x, y, yaw=yaw))
            x += step * np.cos(yaw)
            y += step * np.sin(yaw)
    return np.stack(poses)


def drifting_odometry(truth: np.ndarray, yaw_bias: float) -> np.ndarray:
    """Chain the true steps with a yaw error per step: the classic drifting odometry."""
    out = [truth[0]]
    for i in range(1, len(truth)):
        step = np.linalg.inv(truth[i - 1]) @ truth[i]
        out.append(out[-1] @ step @ pose(0, 0, yaw=yaw_bias))
    return np.stack(out)


ODOMETRY_INFORMATION = np.diag(1 / np.array([0.01, 0.01, 0.01, 0.05, 0.05, 0.05]) ** 2)


def build(odometry: np.ndarray, config: GraphConfig | None = None) -> PoseGraph:
    graph = PoseGraph(config or GraphConfig())
    for p in odometry:
        graph.add_node(p)
    graph.add_prior(0, odometry[0], np.array([1e-4] * 3 + [1e-3] * 3))
    for i in range(1, len(odometry)):
        graph.add_odometry(
            i - 1, i, np.linalg.inv(odometry[i - 1]) @ odometry[i], ODOMETRY_INFORMATION
        )
    return graph


def fix(index: int, position: np.ndarray, std: float = 0.02, alpha: float = 0.0) -> GnssMeasurement:
    return GnssMeasurement(0.0, np.asarray(position, float), np.eye(3) * std**2, index, alpha)


@pytest.mark.parametrize("optimizer", ["lm", "isam2"])
def test_square_loop_with_gnss_beats_drifting_odometry(optimizer: str) -> None:
    truth = square()
    odometry = drifting_odometry(truth, yaw_bias=0.01)
    graph = build(odometry, GraphConfig(optimizer=optimizer))
    for corner in (10, 20, 30, 39):
        graph.add_gnss(fix(corner, truth[corner, :3, 3]), np.zeros(3), GnssConfig())
    solution = graph.optimize()
    drift = np.linalg.norm(odometry[:, :3, 3] - truth[:, :3, 3], axis=1)
    error = np.linalg.norm(solution.poses[:, :3, 3] - truth[:, :3, 3], axis=1)
    assert drift.max() > 2.0  # the odometry alone is far off
    assert error.max() < 0.15
    assert solution.final_error < solution.initial_error


@pytest.mark.parametrize("kernel, survives", [("cauchy", True), ("huber", True), ("none", False)])
def test_one_wrong_fix_cannot_bend_the_trajectory(kernel: str, survives: bool) -> None:
    truth = np.stack([pose(float(i), 0.0) for i in range(30)])
    graph = build(truth)
    config = GnssConfig(advanced=GnssAdvanced(kernel=kernel))
    for i in range(0, 30, 3):
        graph.add_gnss(fix(i, truth[i, :3, 3]), np.zeros(3), config)
    graph.add_gnss(fix(15, truth[15, :3, 3] + [0.0, 5.0, 0.0]), np.zeros(3), config)
    error = np.linalg.norm(graph.optimize().poses[:, :3, 3] - truth[:, :3, 3], axis=1)
    assert (error.max() < 0.1) == survives, error.max()


def test_lever_arm_is_applied_in_the_body_frame() -> None:
    """Node poses turned 90 degrees; the antenna 1 m ahead and 0.5 m up. The fixes are where the
    antenna is, so the optimized LiDAR positions must be 1 m behind them along the heading."""
    lever = np.array([1.0, 0.0, 0.5])
    truth = np.stack([pose(0.0, float(i), yaw=np.pi / 2) for i in range(10)])
    start = truth.copy()
    start[:, :3, 3] += [0.7, -0.4, 0.2]  # initial guess off, prior loose
    graph = PoseGraph(GraphConfig())
    for p in start:
        graph.add_node(p)
    graph.add_prior(0, start[0], np.array([1e-3, 1e-3, 1e-3, 10.0, 10.0, 10.0]))
    for i in range(1, 10):
        graph.add_odometry(i - 1, i, np.linalg.inv(truth[i - 1]) @ truth[i], ODOMETRY_INFORMATION)
    for i in range(10):
        antenna = truth[i, :3, :3] @ lever + truth[i, :3, 3]
        graph.add_gnss(fix(i, antenna, std=0.01), lever, GnssConfig())
    result = graph.optimize().poses
    np.testing.assert_allclose(result[:, :3, 3], truth[:, :3, 3], atol=5e-3)


def test_fix_between_nodes_pulls_both_by_its_time_fraction() -> None:
    """A fix at 30% of the way from node 0 to node 1 must land on the blended antenna position."""
    values = gtsam.Values()
    a, b = pose(0.0, 0.0), pose(1.0, 0.0, yaw=0.2)
    values.insert(X(0), gtsam.Pose3(a))
    values.insert(X(1), gtsam.Pose3(b))
    lever = np.array([0.3, 0.1, 0.8])
    noise = gnss_noise(np.eye(3) * 1e-4, "none", 1.0)
    expected = 0.7 * (a[:3, :3] @ lever + a[:3, 3]) + 0.3 * (b[:3, :3] @ lever + b[:3, 3])
    factor = gnss_factor(X(0), X(1), 0.3, expected, lever, noise)
    assert isinstance(factor, gtsam.CustomFactor)
    assert factor.error(values) == pytest.approx(0.0, abs=1e-12)
    moved = gnss_factor(X(0), X(1), 0.3, expected + [0.01, 0, 0], lever, noise)
    assert moved.error(values) == pytest.approx(0.5 * (0.01 / 0.01) ** 2, rel=1e-9)


def test_between_node_jacobians_match_numerical_derivatives() -> None:
    lever = np.array([0.3, -0.2, 0.9])
    a, b = gtsam.Pose3(pose(1.0, 2.0, 0.3, yaw=0.4)), gtsam.Pose3(pose(1.8, 2.5, 0.2, yaw=0.6))
    noise = gnss_noise(np.eye(3), "none", 1.0)
    factor = gnss_factor(X(0), X(1), 0.4, np.array([1.0, 2.0, 3.0]), lever, noise)
    values = gtsam.Values()
    values.insert(X(0), a)
    values.insert(X(1), b)
    analytic = factor.linearize(values).jacobian()[0]
    numeric = np.zeros((3, 12))
    base = factor.unwhitenedError(values)
    for k in range(12):
        delta = np.zeros(6)
        delta[k % 6] = 1e-7
        moved = gtsam.Values()
        moved.insert(X(0), a.retract(delta) if k < 6 else a)
        moved.insert(X(1), b.retract(delta) if k >= 6 else b)
        numeric[:, k] = (factor.unwhitenedError(moved) - base) / 1e-7
    np.testing.assert_allclose(analytic, numeric, atol=1e-5)


def test_fix_on_a_node_is_gtsams_gps_factor_arm() -> None:
    noise = gnss_noise(np.eye(3) * 0.01, "cauchy", 2.0)
    on_a = gnss_factor(X(3), X(4), 0.0, np.zeros(3), np.ones(3), noise)
    on_b = gnss_factor(X(3), X(4), 1.0, np.zeros(3), np.ones(3), noise)
    assert isinstance(on_a, gtsam.GPSFactorArm) and on_a.keys() == [X(3)]
    assert isinstance(on_b, gtsam.GPSFactorArm) and on_b.keys() == [X(4)]


def test_g2o_holds_nodes_odometry_and_closure_edges(tmp_path) -> None:
    truth = square()
    graph = build(truth)
    last = len(truth) - 1
    closure = (0, last, np.linalg.solve(truth[0], truth[last]), np.diag([1e4] * 3 + [25.0] * 3))
    graph.write_g2o(tmp_path / "graph.g2o", truth, [closure])
    lines = (tmp_path / "graph.g2o").read_text().splitlines()
    assert sum(line.startswith("VERTEX_SE3:QUAT") for line in lines) == len(truth)
    assert sum(line.startswith("EDGE_SE3:QUAT") for line in lines) == len(truth)
    read_graph, read_values = gtsam.readG2o(str(tmp_path / "graph.g2o"), True)
    assert read_values.size() == len(truth)
    edge = read_graph.at(read_graph.size() - 1)
    assert list(edge.keys()) == [0, last]  # g2o's plain integer ids
    assert np.allclose(edge.measured().matrix(), closure[2], atol=1e-6)
    assert edge.noiseModel().R()[5, 5] ** 2 == pytest.approx(25.0)


def test_relative_covariance_of_known_nodes_is_each_pairs_own() -> None:
    """The nodes named up front get their covariances from one joint marginal of them all; each
    pair's agrees with that pair's own joint marginal, also for a pair outside the named nodes."""
    truth = square()
    graph = build(drifting_odometry(truth, yaw_bias=0.01))
    graph.add_gnss(fix(20, truth[20, :3, 3]), np.zeros(3), GnssConfig())
    solution = graph.optimize()
    anchors = [0, 7, 15, 22, 31]
    batch = graph.relative_covariance(solution, anchors)
    single = graph.relative_covariance(solution)
    for i, j in [(0, 22), (7, 31), (15, 7), (22, 22), (3, 31)]:
        expected = single(i, j) if i != j else np.zeros((6, 6))
        np.testing.assert_allclose(batch(i, j), expected, rtol=1e-8, atol=1e-12)
    assert np.linalg.eigvalsh(batch(7, 31)[3:, 3:]).max() > 1e-3  # loose: a real spread


def test_the_factored_graph_goes_once_the_known_nodes_joint_is_out(monkeypatch) -> None:
    """An hour's factored graph takes tens of MB: once the joint of the named nodes is computed,
    nothing holds it; a pair outside them factors the graph again, once."""
    live: weakref.WeakSet = weakref.WeakSet()
    made = []

    class Counted(gtsam.Marginals):
        def __init__(self, *args) -> None:
            super().__init__(*args)
            live.add(self)
            made.append(1)

    monkeypatch.setattr(gtsam, "Marginals", Counted)
    truth = square()
    graph = build(drifting_odometry(truth, yaw_bias=0.01))
    covariance = graph.relative_covariance(graph.optimize(), [0, 7, 15])
    for i, j in [(0, 7), (7, 15), (15, 0)]:
        covariance(i, j)
    gc.collect()
    assert len(made) == 1 and len(live) == 0
    covariance(3, 31)
    covariance(4, 30)
    assert len(made) == 2 and len(live) == 1
