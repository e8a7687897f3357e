"""The pose graph: a Pose3 node per scan, odometry between-factors, a prior on the first pose,
GNSS factors at their exact times; solved in one batch (Levenberg-Marquardt) or with iSAM2."""

from __future__ import annotations

from collections.abc import Callable, Sequence
from dataclasses import dataclass
from pathlib import Path

import gtsam
import numpy as np
from gtsam.symbol_shorthand import X

from slam.config.gnss import GnssConfig
from slam.config.graph import GraphConfig
from slam.gnss.factor import gnss_factor, gnss_noise
from slam.gnss.fixes import GnssMeasurement
from slam.io.atomic import atomic_path
from slam.odometry.degeneracy import adjoint


@dataclass
class Solution:
    poses: np.ndarray  # (N, 4, 4) optimized
    initial_error: float
    final_error: float
    iterations: int
    values: gtsam.Values  # every variable, for marginals and the next solve


class PoseGraph:
    """Factors are kept with the highest node they touch, so that iSAM2 can take them in order."""

    def __init__(self, config: GraphConfig) -> None:
        self.config = config
        self.initial = gtsam.Values()
        self.factors: list[tuple[int, gtsam.NonlinearFactor]] = []
        self.odometry_graph = gtsam.NonlinearFactorGraph()  # graph.g2o (write_g2o adds closures)
        self.nodes = 0

    def add_node(self, pose: np.ndarray) -> int:
        self.initial.insert(X(self.nodes), gtsam.Pose3(pose))
        self.nodes += 1
        return self.nodes - 1

    def add_prior(self, index: int, pose: np.ndarray, sigmas: np.ndarray) -> None:
        noise = gtsam.noiseModel.Diagonal.Sigmas(np.asarray(sigmas, dtype=np.float64))
        self._add(index, gtsam.PriorFactorPose3(X(index), gtsam.Pose3(pose), noise))

    def add_odometry(self, i: int, j: int, relative: np.ndarray, information: np.ndarray) -> None:
        """`relative` is node j in node i's frame; `information` 6x6 in GTSAM's (rot, trans)
        order, over perturbations of node j in its own frame."""
        noise = gtsam.noiseModel.Gaussian.Information(np.asarray(information, dtype=np.float64))
        factor = gtsam.BetweenFactorPose3(X(i), X(j), gtsam.Pose3(relative), noise)
        self.odometry_graph.add(factor)
        self._add(max(i, j), factor)

    def add_gnss(self, m: GnssMeasurement, lever: np.ndarray, config: GnssConfig) -> None:
        last = self.nodes - 1
        j = min(m.index + 1, last)
        noise = gnss_noise(m.covariance, config.advanced.kernel, config.advanced.kernel_width)
        self._add(j, gnss_factor(X(m.index), X(j), m.alpha, m.enu, lever, noise))

    def add_variable(self, key: int, value: object) -> None:
        """A variable beside the poses (an IMU velocity or bias), with its initial value."""
        self.initial.insert(key, value)

    def add_factor(self, factor: gtsam.NonlinearFactor) -> None:
        """Any other factor (a loop closure, the IMU), kept with the highest node it touches."""
        top = max(gtsam.Symbol(key).index() for key in factor.keys())
        self._add(int(top), factor)

    def remove_factor(self, factor: gtsam.NonlinearFactor) -> None:
        """Take back a factor added with `add_factor` (a closure found inconsistent)."""
        kept = [(top, f) for top, f in self.factors if f is not factor]
        if len(kept) == len(self.factors):
            raise ValueError("remove_factor: the factor is not in the graph")
        self.factors = kept

    def _add(self, top: int, factor: gtsam.NonlinearFactor) -> None:
        self.factors.append((top, factor))

    def start_from(self, solution: Solution) -> None:
        """Take a solution as the initial values of the next solve (after adding factors)."""
        self.initial = solution.values

    def relative_covariance(
        self, solution: Solution, nodes: Sequence[int] = ()
    ) -> Callable[[int, int], np.ndarray]:
        """Covariance (6x6, GTSAM's tangent of X(i)^-1 X(j)) of node j relative to node i, from
        the joint marginals of the pose factors at the solution: what the scans and fixes say
        about how far apart two nodes are. The IMU's factors are left out (it would only
        tighten the bound, and its velocity and bias blocks make the system too ill-conditioned
        to factor for marginals).

        The joint marginal of `nodes` (those the pairs will join, e.g. the submaps' anchors) is
        computed once, at the first call: a pair's own joint costs a pass along the graph, so
        asking every pair of an hour's submaps alone would take longer than the drive. The
        factored graph goes once that joint is out (an hour's takes about 70 MB); a pair outside
        `nodes` factors it again, once."""
        values = gtsam.Values()
        for i, pose in enumerate(solution.poses):
            values.insert(X(i), gtsam.Pose3(pose))
        known = set(nodes)
        marginals: list[gtsam.Marginals] = []  # factored when first needed: often none comes
        joints: list[gtsam.JointMarginal] = []

        def factored() -> gtsam.Marginals:
            poses_only = gtsam.NonlinearFactorGraph()
            for _, factor in self.factors:
                if all(chr(gtsam.Symbol(key).chr()) == "x" for key in factor.keys()):
                    poses_only.add(factor)
            return gtsam.Marginals(poses_only, values)

        def joint_of(i: int, j: int) -> np.ndarray:
            if known and not joints:
                keys = gtsam.KeyVector([X(k) for k in sorted(known)])
                joints.append(factored().jointMarginalCovariance(keys))
            if joints and i in known and j in known:
                at = joints[0].at
                return np.block(
                    [[at(X(i), X(i)), at(X(i), X(j))], [at(X(j), X(i)), at(X(j), X(j))]]
                )
            if not marginals:
                marginals.append(factored())
            keys = gtsam.KeyVector([X(i), X(j)])
            return marginals[0].jointMarginalCovariance(keys).fullMatrix()

        def covariance(i: int, j: int) -> np.ndarray:
            joint = joint_of(i, j)
            pi, pj = values.atPose3(X(i)), values.atPose3(X(j))
            jac = np.hstack([-adjoint(pi.between(pj).inverse().matrix()), np.eye(6)])
            return jac @ joint @ jac.T

        return covariance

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
            params.setMaxIterations(self.config.advanced.max_iterations)
            optimizer = gtsam.LevenbergMarquardtOptimizer(graph, self.initial, params)
            values = optimizer.optimize()
            iterations = optimizer.iterations()
        poses = np.stack([values.atPose3(X(i)).matrix() for i in range(self.nodes)])
        return Solution(
            poses, float(initial_error), float(graph.error(values)), int(iterations), values
        )

    def _isam2(self) -> gtsam.Values:
        """Nodes in order, each with the factors it completes, then relinearisation passes."""
        params = gtsam.ISAM2Params()
        params.relinearizeSkip = 1  # robust kernels re-weigh with every relinearisation
        params.setRelinearizeThreshold(0.01)
        isam = gtsam.ISAM2(params)
        by_top: dict[int, list[gtsam.NonlinearFactor]] = {}
        for top, factor in self.factors:
            by_top.setdefault(top, []).append(factor)
        by_node: dict[int, list[int]] = {}  # every variable of a node: X, and V, B with an IMU
        for key in self.initial.keys():
            by_node.setdefault(gtsam.Symbol(key).index(), []).append(key)
        batch_graph, batch_values = gtsam.NonlinearFactorGraph(), gtsam.Values()
        for i in range(self.nodes):
            for key in by_node.get(i, []):
                _copy_value(self.initial, key, batch_values)
            for factor in by_top.get(i, []):
                batch_graph.add(factor)
            if i % 10 == 9 or i == self.nodes - 1:
                isam.update(batch_graph, batch_values)
                batch_graph, batch_values = gtsam.NonlinearFactorGraph(), gtsam.Values()
        graph, error = self.graph(), np.inf
        for _ in range(self.config.advanced.max_iterations):  # relinearise until the error settles
            isam.update()
            now = graph.error(isam.calculateEstimate())
            if now > error * (1 - 1e-5):
                break
            error = now
        return isam.calculateEstimate()

    def write_g2o(
        self,
        path: Path,
        poses: np.ndarray,
        closures: Sequence[tuple[int, int, np.ndarray, np.ndarray]] = (),
    ) -> None:
        """Nodes, odometry edges and the loop closures' edges (i, j, j in i, 6x6 information;
        g2o has no robust kernel) in g2o's SE3:QUAT format (g2o has no GNSS edge)."""
        values = gtsam.Values()
        for i, pose in enumerate(poses):
            values.insert(X(i), gtsam.Pose3(pose))
        edges = gtsam.NonlinearFactorGraph(self.odometry_graph)
        for i, j, relative, information in closures:
            noise = gtsam.noiseModel.Gaussian.Information(np.asarray(information, np.float64))
            edges.add(gtsam.BetweenFactorPose3(X(i), X(j), gtsam.Pose3(relative), noise))
        with atomic_path(path) as tmp:
            gtsam.writeG2o(edges, values, str(tmp))


def _copy_value(source: gtsam.Values, key: int, target: gtsam.Values) -> None:
    """One variable from `source` into `target` (the Python wrapper has no untyped copy)."""
    kind = chr(gtsam.Symbol(key).chr())
    if kind == "x":
        target.insert(key, source.atPose3(key))
    elif kind == "v":
        target.insert(key, source.atVector(key))
    elif kind == "b":
        target.insert(key, source.atConstantBias(key))
    elif kind == "a":
        target.insert(key, source.atPoint3(key))
    else:
        raise ValueError(f"no copy for variable {gtsam.Symbol(key).string()}")
