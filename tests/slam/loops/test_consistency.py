"""Closures checked against the graph: a closure slid along a row is dropped after the solve,
the closures that agree with each other and with the odometry stay."""

from __future__ import annotations

import gtsam
import numpy as np
import pytest
from gtsam.symbol_shorthand import X

from slam.config.graph import GraphConfig
from slam.config.loops import LoopAdvanced
from slam.graph.pose_graph import PoseGraph
from slam.loops.closure import INCONSISTENT, LoopClosure
from slam.loops.consistency import closure_residual, solve_with_closures
from slam.loops.search import LoopSearch


def _pose(x: float, y: float, yaw: float) -> np.ndarray:
    return gtsam.Pose3(gtsam.Rot3.Yaw(yaw), gtsam.Point3(x, y, 0.0)).matrix()


def _serpentine() -> np.ndarray:
    """40 m east at y = 0, a U-turn, 40 m back west at y = 6: nodes 1 m apart."""
    out = [_pose(float(x), 0.0, 0.0) for x in range(41)]
    out += [_pose(40 + 3 * np.sin(a), 3 - 3 * np.cos(a), a) for a in np.linspace(0.3, np.pi, 10)]
    out += [_pose(float(x), 6.0, np.pi) for x in range(39, -1, -1)]
    return np.stack(out)


def _drifted_graph(truth: np.ndarray, optimizer: str = "lm") -> tuple[PoseGraph, np.ndarray]:
    """Odometry that turns 0.03 degrees too far each step (drift), tightly weighted."""
    graph = PoseGraph(GraphConfig(optimizer=optimizer))
    bias = gtsam.Pose3(gtsam.Rot3.Yaw(np.deg2rad(0.03)), gtsam.Point3(0, 0, 0)).matrix()
    poses = [truth[0]]
    information = np.diag([1 / 0.002**2] * 3 + [1 / 0.02**2] * 3)
    for i in range(1, len(truth)):
        step = np.linalg.solve(truth[i - 1], truth[i]) @ bias
        poses.append(poses[-1] @ step)
    for i, pose in enumerate(poses):
        graph.add_node(pose)
        if i:
            graph.add_odometry(i - 1, i, np.linalg.solve(poses[i - 1], pose), information)
    graph.add_prior(0, truth[0], np.full(6, 1e-3))
    return graph, np.stack(poses)


def _closure(truth: np.ndarray, i: int, j: int, slide: float = 0.0) -> LoopClosure:
    relative = np.linalg.solve(truth[i], truth[j])
    relative[1, 3] += slide  # across the row, in i's frame
    return LoopClosure(i, j, relative, 0.9, 0.8, 0.05, 0.1, 0.5)


def _opposite(truth: np.ndarray, i: int) -> int:
    """The node of the return pass beside node i of the first pass."""
    return int(np.argmin(np.linalg.norm(truth[51:, :3, 3] - truth[i, :3, 3], axis=1))) + 51


def _position_error(solution_poses: np.ndarray, truth: np.ndarray) -> float:
    return float(np.linalg.norm(solution_poses[:, :3, 3] - truth[:, :3, 3], axis=1).max())


def _searched(
    truth: np.ndarray, pairs: list[tuple[int, int]], slid: dict[int, float]
) -> LoopSearch:
    """The closures of `pairs`, and one slid across the row by `slid[i]` m at each node i."""
    search = LoopSearch(candidates=len(pairs) + len(slid))
    search.accepted = [_closure(truth, i, j) for i, j in pairs]
    for k, (i, slide) in enumerate(slid.items()):
        search.accepted.insert(2 + k, _closure(truth, i, _opposite(truth, i), slide=slide))
    return search


@pytest.mark.parametrize("optimizer", ["lm", "isam2"])
def test_a_closure_slid_along_the_row_is_dropped_and_the_rest_kept(optimizer: str) -> None:
    truth = _serpentine()
    pairs = [(i, _opposite(truth, i)) for i in (5, 15, 25, 35)]
    graph, _ = _drifted_graph(truth, optimizer)
    start = graph.optimize()
    config = LoopAdvanced()
    clean = solve_with_closures(graph, start, _searched(truth, pairs, {}), config)
    assert _position_error(start.poses, clean.poses) > 0.5  # the drift the closures remove

    graph, _ = _drifted_graph(truth, optimizer)
    search = _searched(truth, pairs, {20: 0.6})
    solution = solve_with_closures(graph, start, search, config)

    assert [(c.i, c.j) for c in search.accepted] == pairs
    assert [(r.i, r.j, r.reason) for r in search.rejected] == [
        (20, _opposite(truth, 20), INCONSISTENT)
    ]
    assert search.rejected[0].residual > 4.7
    assert _position_error(solution.poses, clean.poses) < 1e-3
    assert all(closure_residual(c, solution.poses, config) < 1.0 for c in search.accepted)
    assert search.summary()["rejections"][0]["residual"] == pytest.approx(
        search.rejected[0].residual, abs=1e-3
    )
    # without the test (probability 1) the slid closure stays and bends the graph
    graph, _ = _drifted_graph(truth, optimizer)
    kept = _searched(truth, pairs, {20: 0.6})
    off = LoopAdvanced(consistency_probability=1.0)
    assert _position_error(solve_with_closures(graph, start, kept, off).poses, clean.poses) > 0.01
    assert len(kept.accepted) == 5


def test_two_slid_closures_are_dropped_worst_first() -> None:
    truth = _serpentine()
    pairs = [(i, _opposite(truth, i)) for i in (5, 15, 25, 35)]
    graph, _ = _drifted_graph(truth)
    start = graph.optimize()
    search = _searched(truth, pairs, {20: 0.6, 30: -1.2})

    solve_with_closures(graph, start, search, LoopAdvanced())

    assert [(c.i, c.j) for c in search.accepted] == pairs
    assert [r.i for r in search.rejected] == [30, 20]
    assert len(graph.factors) == graph.nodes + len(pairs)  # prior, odometry, kept closures


def test_a_single_closure_that_corrects_the_drift_is_kept() -> None:
    truth = _serpentine()
    graph, _ = _drifted_graph(truth)
    start = graph.optimize()
    search = LoopSearch(candidates=1)
    search.accepted = [_closure(truth, 0, len(truth) - 1)]

    solution = solve_with_closures(graph, start, search, LoopAdvanced())

    assert len(search.accepted) == 1 and not search.rejected
    end = solution.poses[-1, :3, 3] - truth[-1, :3, 3]
    assert np.linalg.norm(end) < 0.1 < np.linalg.norm(start.poses[-1, :3, 3] - truth[-1, :3, 3])


def test_the_residual_is_what_the_closure_factor_costs_without_its_kernel() -> None:
    rng = np.random.default_rng(2)
    a = gtsam.Pose3.Expmap(rng.normal(0, 0.5, 6)).matrix()
    b = gtsam.Pose3.Expmap(rng.normal(0, 0.5, 6)).matrix()
    measured = np.linalg.solve(a, b) @ gtsam.Pose3.Expmap(rng.normal(0, 0.05, 6)).matrix()
    root = rng.normal(size=(6, 6))
    information = root @ root.T + np.eye(6)  # full, not diagonal: the frame matters
    closure = LoopClosure(0, 1, measured, 0.9, 0.8, 0.05, 0.1, 0.5, information)
    factor = gtsam.BetweenFactorPose3(
        X(0), X(1), gtsam.Pose3(measured), gtsam.noiseModel.Gaussian.Information(information)
    )
    values = gtsam.Values()
    values.insert(X(0), gtsam.Pose3(a))
    values.insert(X(1), gtsam.Pose3(b))
    residual = closure_residual(closure, np.stack([a, b]), LoopAdvanced())
    assert residual**2 == pytest.approx(2 * factor.error(values), rel=1e-9)


def test_the_residual_is_zero_at_the_measurement_and_counts_sigmas() -> None:
    truth = _serpentine()
    closure = _closure(truth, 5, _opposite(truth, 5))
    config = LoopAdvanced(sigma_translation=0.1)
    assert closure_residual(closure, truth, config) == pytest.approx(0.0, abs=1e-9)
    slid = _closure(truth, 5, _opposite(truth, 5), slide=0.3)
    assert closure_residual(slid, truth, config) == pytest.approx(3.0, rel=1e-6)
    slid.information = np.diag([1e4] * 3 + [1.0, 1e-2, 1.0])  # across the row: loosened
    assert closure_residual(slid, truth, config) == pytest.approx(0.03, rel=1e-6)
