"""The pose graph: a Pose3 node per scan, odometry between-factors, a prior on the first pose,
GNSS factors at their exact times; solved in one batch (Levenberg-Marquardt) or with iSAM2."""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import gtsam
import numpy as np
from gtsam.symbol_shorthand import X

from slam.config.gnss import GnssConfig
from slam.config.graph import GraphConfig
from slam.gnss_factor import gnss_factor, gnss_noise
from slam.gnss_factors import GnssMeasurement
from slam.io.atomic import atomic_path


@dataclass
class Solution:
    poses: np.ndarray  # (N, 4, 4) optimized
    initial_error: float
    final_error: float
    iterations: int


class PoseGraph:
    """Factors are kept with the highest node they touch, so that iSAM2 can take them in order."""

    def __init__(self, config: GraphConfig) -> None:
        self.config = config
        self.initial = gtsam.Values()
        self.factors: list[tuple[int, gtsam.NonlinearFactor]] = []
        self.odometry_graph = gtsam.NonlinearFactorGraph()  # what graph.g2o holds
        self.nodes = 0

    def add_node(self, pose: np.ndarray) -> int:
        self.initial.insert(X(self.nodes), gtsam.Pose3(pose))
        self.nodes += 1
        return self.nodes - 1

    def add_prior(self, index: int, pose: np.ndarray, sigmas: np.ndarray) -> None:
        noise = gtsam.noiseModel.Diagonal.Sigmas(np.asarray(sigmas, dtype=np.float64))
        self._add(index, gtsam.PriorFactorPose3(X(index), gtsam.Pose3(pose), noise))

    def add_odometry(self, i: int, j: int, relative: np.ndarray, sigmas: np.ndarray) -> None:
        """`relative` is node j in node i's frame; `sigmas` in GTSAM's (rot, trans) order."""
        noise = gtsam.noiseModel.Diagonal.Sigmas(np.asarray(sigmas, dtype=np.float64))
        factor = gtsam.BetweenFactorPose3(X(i), X(j), gtsam.Pose3(relative), noise)
        self.odometry_graph.add(factor)
        self._add(max(i, j), factor)

    def add_gnss(self, m: GnssMeasurement, lever: np.ndarray, config: GnssConfig) -> None:
        last = self.nodes - 1
        j = min(m.index + 1, last)
        noise = gnss_noise(m.covariance, config.kernel, config.kernel_width)
        self._add(j, gnss_factor(X(m.index), X(j), m.alpha, m.enu, lever, noise))

    def _add(self, top: int, factor: gtsam.NonlinearFactor) -> None:
        self.factors.append((top, factor))

    def graph(self) -> gtsam.NonlinearFactorGraph:
        graph = gtsam.NonlinearFactorGraph()
        for _, factor in self.factors:
            graph.add(factor)
        return graph

    def optimize(self) -> Solution:
        graph = self.graph()
        initial_error = graph.error(self.initial)
        if self.config.optimizer == "isam2":
            values, iterations = self._isam2(), self.nodes
        else:
            params = gtsam.LevenbergMarquardtParams()
            params.setMaxIterations(self.config.max_iterations)
            optimizer = gtsam.LevenbergMarquardtOptimizer(graph, self.initial, params)
            values = optimizer.optimize()
            iterations = optimizer.iterations()
        poses = np.stack([values.atPose3(X(i)).matrix() for i in range(self.nodes)])
        return Solution(poses, float(initial_error), float(graph.error(values)), int(iterations))

    def _isam2(self) -> gtsam.Values:
        """Nodes in order, each with the factors it completes, then relinearisation passes."""
        params = gtsam.ISAM2Params()
        params.relinearizeSkip = 1  # robust kernels re-weigh with every relinearisation
        params.setRelinearizeThreshold(0.01)
        isam = gtsam.ISAM2(params)
        by_top: dict[int, list[gtsam.NonlinearFactor]] = {}
        for top, factor in self.factors:
            by_top.setdefault(top, []).append(factor)
        batch_graph, batch_values = gtsam.NonlinearFactorGraph(), gtsam.Values()
        for i in range(self.nodes):
            batch_values.insert(X(i), self.initial.atPose3(X(i)))
            for factor in by_top.get(i, []):
                batch_graph.add(factor)
            if i % 10 == 9 or i == self.nodes - 1:
                isam.update(batch_graph, batch_values)
                batch_graph, batch_values = gtsam.NonlinearFactorGraph(), gtsam.Values()
        graph, error = self.graph(), np.inf
        for _ in range(self.config.max_iterations):  # relinearise until the error settles
            isam.update()
            now = graph.error(isam.calculateEstimate())
            if now > error * (1 - 1e-5):
                break
            error = now
        return isam.calculateEstimate()

    def write_g2o(self, path: Path, poses: np.ndarray) -> None:
        """Nodes and odometry edges in g2o's SE3:QUAT format (g2o has no GNSS edge)."""
        values = gtsam.Values()
        for i, pose in enumerate(poses):
            values.insert(X(i), gtsam.Pose3(pose))
        with atomic_path(path) as tmp:
            gtsam.writeG2o(self.odometry_graph, values, str(tmp))
