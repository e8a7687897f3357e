"""The IMU in the pose graph: velocity and bias states at every scan node, a preintegrated
CombinedImuFactor between consecutive nodes, priors on the first velocity and bias.

The graph's frame is levelled by gravity (and at most turned about the vertical into ENU), so
gravity is -z there; its magnitude comes from the data unless configured.
"""

from __future__ import annotations

from dataclasses import dataclass

import gtsam
import numpy as np
from gtsam.symbol_shorthand import B, V

from slam.config import SlamConfig
from slam.graph import PoseGraph, Solution
from slam.imu_factors import (
    ImuTrack,
    bias_prior,
    imu_extrinsic,
    imu_factor,
    imu_params,
    initial_velocities,
    measured_gravity,
    preintegrate,
    velocity_prior,
)

_UNKNOWN_VELOCITY = 100.0  # m/s: where no IMU interval reaches a node, its velocity is free
_GAP_BIAS_SIGMA = 1.0  # bias change allowed across an interval without IMU samples


@dataclass
class ImuInGraph:
    """What the IMU contributed, for run.json."""

    samples: int
    intervals: int  # node pairs with a preintegrated factor
    uncovered: int  # node pairs the samples did not cover
    gravity: float  # m/s^2, measured or configured

    def summary(self, solution: Solution) -> dict:
        values = solution.values
        last = None
        for i in range(solution.poses.shape[0] - 1, -1, -1):
            if values.exists(B(i)):
                last = values.atConstantBias(B(i))
                break
        return {
            "samples": self.samples,
            "factors": self.intervals,
            "uncovered_intervals": self.uncovered,
            "gravity": self.gravity,
            "final_bias": None
            if last is None
            else {
                "accelerometer": np.array(last.accelerometer()).tolist(),
                "gyroscope": np.array(last.gyroscope()).tolist(),
            },
        }


def add_imu(
    graph: PoseGraph, track: ImuTrack, stamps: np.ndarray, poses: np.ndarray, config: SlamConfig
) -> ImuInGraph:
    """V(i), B(i) for every node and the IMU factors between consecutive ones; `poses` are the
    nodes' initial poses in the graph's frame (their differences give the initial velocities)."""
    c = config.imu
    gravity = c.gravity or measured_gravity(track, float(stamps[0]), c.gravity_window)
    extrinsic = imu_extrinsic(config.input.imu_rotation, c.translation or (0.0, 0.0, 0.0))
    params = imu_params(c, extrinsic, gravity)
    zero = gtsam.imuBias.ConstantBias()
    velocities = initial_velocities(poses, stamps)
    for i, velocity in enumerate(velocities):
        graph.add_variable(V(i), np.asarray(velocity, dtype=np.float64))
        graph.add_variable(B(i), zero)
    graph.add_factor(velocity_prior(0, velocities[0], c))
    graph.add_factor(bias_prior(0, c))
    intervals = uncovered = 0
    for i in range(1, len(stamps)):
        pim = preintegrate(track, float(stamps[i - 1]), float(stamps[i]), params, zero)
        if pim is not None:
            graph.add_factor(imu_factor(i - 1, i, pim))
            intervals += 1
            continue
        uncovered += 1  # keep V(i) and B(i) determined: a free velocity, a loose bias step
        free = gtsam.noiseModel.Isotropic.Sigma(3, _UNKNOWN_VELOCITY)
        graph.add_factor(gtsam.PriorFactorVector(V(i), np.asarray(velocities[i]), free))
        step = gtsam.noiseModel.Isotropic.Sigma(6, _GAP_BIAS_SIGMA)
        graph.add_factor(gtsam.BetweenFactorConstantBias(B(i - 1), B(i), zero, step))
    return ImuInGraph(len(track), intervals, uncovered, float(gravity))
