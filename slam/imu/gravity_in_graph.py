"""Gravity in the pose graph: the tilt of every second held to the accelerometer.

Without GNSS, only gravity sees the map's tilt. The odometry's pitch and roll drift by a few
milliradians over a 100 m row, and one milliradian of pitch is 0.1 m of height 100 m further.
Over a pair of consecutive spans the LiDAR's registered mean velocity changes by the specific
force turned into the map frame, plus gravity times the span (slam/imu/accel_fit.py). The turns
within the pair come from the odometry, which is exact over seconds, so the specific force can
be summed in the frame of the pair's middle node k: R_k (F + T b) = dv - g W, with F and T the
sums in node k's frame, b the accelerometer's bias, W the pair's weight and g = (0, 0, -|g|) in
the graph's levelled frame. The factor holds the up direction in node k's frame:
|g| W R_k^T z = F + T b - R_k^T dv, with R_k^T dv taken at the initial guess (a velocity change
of centimetres a second, turned by milliradians). So it sees the node's tilt and not its
heading: the horizontal accelerations would otherwise pull on the heading, which the odometry
holds only as a random walk over a drive. One factor per pair, a bias per pair that walks slowly
between pairs, the first bias held within a MEMS part's offset.
"""

from __future__ import annotations

from dataclasses import dataclass

import gtsam
import numpy as np
from gtsam.symbol_shorthand import A, X

from slam.config import SlamConfig
from slam.graph.pose_graph import PoseGraph, Solution
from slam.imu.accel_fit import velocity_changes
from slam.imu.preintegration import ImuTrack, configured_extrinsic, local_gravity


@dataclass
class _Pair:
    """One pair of spans: what its tilt factor compares (see `tilt_error`)."""

    node: int
    weight: float
    measured: np.ndarray
    turn: np.ndarray


@dataclass
class GravityInGraph:
    """What gravity contributed, for run.json."""

    pairs: list[_Pair]  # one tilt factor each; its middle node carries its bias
    gravity: float  # m/s^2, measured or configured

    def summary(self, solution: Solution) -> dict:
        values = solution.values
        misfit = [
            np.linalg.norm(
                tilt_error(
                    p.weight,
                    p.measured,
                    p.turn,
                    values.atPose3(X(p.node)).rotation().matrix(),
                    np.asarray(values.atPoint3(A(p.node))),
                )
            )  # fmt: skip
            for p in self.pairs
        ]
        return {
            "factors": len(self.pairs),
            "gravity": self.gravity,
            "misfit_rms": float(np.sqrt(np.mean(np.square(misfit)))),
            "final_bias": np.asarray(values.atPoint3(A(self.pairs[-1].node))).tolist(),
        }


def tilt_error(
    weight: float, measured: np.ndarray, turn: np.ndarray, rotation: np.ndarray, bias: np.ndarray
) -> np.ndarray:
    """weight R_k^T z - measured - turn b: the up direction in node k's frame, scaled by gravity
    times the pair's weight, against what the accelerometer and the registered velocity change
    leave for gravity. Blind to a turn of node k about the vertical."""
    return weight * rotation[2] - measured - turn @ bias  # R^T z: the rotation's third row


def tilt_jacobians(
    weight: float, turn: np.ndarray, rotation: np.ndarray
) -> tuple[np.ndarray, np.ndarray]:
    """`tilt_error`'s Jacobians over node k (GTSAM's rotation-first tangent, right-perturbed)
    and over the bias."""
    up = weight * rotation[2]
    skew = np.array([[0.0, -up[2], up[1]], [up[2], 0.0, -up[0]], [-up[1], up[0], 0.0]])
    return np.hstack([skew, np.zeros((3, 3))]), -turn


def tilt_factor(pair: _Pair, pose: np.ndarray, sigma: float) -> gtsam.LinearContainerFactor:
    """The pair's tilt factor linearised at the node's initial pose and a zero bias. The error
    is linear in the bias; in the pose it is exact for any turn about the vertical and off by
    the square of the tilt change (milliradians) otherwise. A linear factor, not a Python one:
    GTSAM hands a Python factor a copy of every value at each evaluation, which on an hour's
    graph is most of the solve. Gaussian: a robust kernel weighed at the initial residual
    would take the unknown bias for an outlier."""
    rotation = pose[:3, :3]
    residual = tilt_error(pair.weight, pair.measured, pair.turn, rotation, np.zeros(3))
    jx, ja = tilt_jacobians(pair.weight, pair.turn, rotation)
    noise = gtsam.noiseModel.Isotropic.Sigma(3, sigma)
    linear = gtsam.JacobianFactor(X(pair.node), jx, A(pair.node), ja, -residual, noise)
    at = gtsam.Values()
    at.insert(X(pair.node), gtsam.Pose3(pose))
    at.insert(A(pair.node), gtsam.Point3(0.0, 0.0, 0.0))
    return gtsam.LinearContainerFactor(linear, at)


def add_gravity(
    graph: PoseGraph,
    track: ImuTrack,
    stamps: np.ndarray,
    poses: np.ndarray,
    config: SlamConfig,
) -> GravityInGraph | None:
    """A tilt factor per pair of one-second spans and a bias at its middle node; `poses` are the
    nodes' initial poses in the graph's levelled frame. None with fewer than two pairs."""
    c = config.imu.advanced
    changes = velocity_changes(stamps, poses, track.stamps, track.accel)
    if len(changes.dv) < 2:
        return None
    gravity = local_gravity(track, float(stamps[0]), config)
    r = configured_extrinsic(config)[:3, :3]  # input.imu_rotation
    pairs = []
    previous = None
    for j, k in enumerate(changes.centre):
        node = int(k)
        to_body = poses[node, :3, :3].T  # the velocity change turned with the initial guess:
        measured = to_body @ (np.einsum("abc,bc->a", changes.force[j], r) - changes.dv[j])
        turn = to_body @ changes.turn[j] @ r  # a tilt of milliradians turns it by as little
        pair = _Pair(node, gravity * changes.weight[j], measured, turn)
        graph.add_variable(A(node), gtsam.Point3(0.0, 0.0, 0.0))
        graph.add_factor(tilt_factor(pair, poses[node], c.gravity_sigma))
        pairs.append(pair)
        if previous is None:
            held = gtsam.noiseModel.Isotropic.Sigma(3, c.accel_bias_sigma)
            graph.add_factor(gtsam.PriorFactorPoint3(A(node), gtsam.Point3(0.0, 0.0, 0.0), held))
        else:
            walk = c.accel_bias_walk * np.sqrt(max(stamps[node] - stamps[previous], 1e-3))
            step = gtsam.noiseModel.Isotropic.Sigma(3, walk)
            graph.add_factor(
                gtsam.BetweenFactorPoint3(A(previous), A(node), gtsam.Point3(0.0, 0.0, 0.0), step)
            )
        previous = node
    return GravityInGraph(pairs, float(gravity))
