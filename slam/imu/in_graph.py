"""The IMU in the pose graph: velocity and bias states at keyframe nodes (one per
`imu.advanced.keyframe_interval` seconds), a preintegrated CombinedImuFactor between consecutive
keyframes, priors on the first velocity and bias.

Keyframes, not every scan: scan-to-map odometry jitters by more than it drifts (its errors do not
accumulate), while its between-factors are calibrated on the drift. Between consecutive scans the
IMU would see that jitter as a conflict; over a second, both sensors' errors are of a size.

The graph's frame is levelled by gravity (and at most turned about the vertical into ENU), so
gravity is -z there; its magnitude comes from the data unless configured.
"""

from __future__ import annotations

from dataclasses import dataclass

import gtsam
import numpy as np
from gtsam.symbol_shorthand import B, V

from slam.config import SlamConfig
from slam.graph.pose_graph import PoseGraph, Solution
from slam.imu.preintegration import (
    ImuTrack,
    bias_prior,
    configured_extrinsic,
    imu_factor,
    imu_params,
    initial_velocities,
    local_gravity,
    preintegrate,
    velocity_prior,
)

_UNKNOWN_VELOCITY = 100.0  # m/s: where no IMU interval reaches a node, its velocity is free
_GAP_BIAS_SIGMA = 1.0  # bias change allowed across an interval without IMU samples


@dataclass
class ImuInGraph:
    """What the IMU contributed, for run.json."""

    samples: int
    keyframes: list[int]  # the nodes with velocity and bias states
    intervals: int  # keyframe pairs with a preintegrated factor
    uncovered: int  # keyframe pairs the samples did not cover
    gravity: float  # m/s^2, measured or configured

    def summary(self, solution: Solution) -> dict:
        last = solution.values.atConstantBias(B(self.keyframes[-1]))
        return {
            "samples": self.samples,
            "keyframes": len(self.keyframes),
            "factors": self.intervals,
            "uncovered_intervals": self.uncovered,
            "gravity": self.gravity,
            "final_bias": {
                "accelerometer": np.array(last.accelerometer()).tolist(),
                "gyroscope": np.array(last.gyroscope()).tolist(),
            },
        }


def keyframes(stamps: np.ndarray, interval: float) -> list[int]:
    """The first node, then each node at least `interval` seconds after the previous keyframe,
    and the last node."""
    chosen = [0]
    for i in range(1, len(stamps)):
        if stamps[i] - stamps[chosen[-1]] >= interval:
            chosen.append(i)
    if chosen[-1] != len(stamps) - 1:
        chosen.append(len(stamps) - 1)
    return chosen


def add_imu(
    graph: PoseGraph, track: ImuTrack, stamps: np.ndarray, poses: np.ndarray, config: SlamConfig
) -> ImuInGraph:
    """V(k), B(k) at every keyframe k and the IMU factors between consecutive ones; `poses` are
    the nodes' initial poses in the graph's frame (their differences give the initial
    velocities)."""
    c = config.imu.advanced
    gravity = local_gravity(track, float(stamps[0]), config)
    extrinsic = configured_extrinsic(config)
    params = imu_params(c, extrinsic, gravity)
    zero = gtsam.imuBias.ConstantBias()
    keys = keyframes(stamps, c.keyframe_interval)
    velocities = initial_velocities(poses[keys], stamps[keys])
    for k, velocity in zip(keys, velocities, strict=True):
        graph.add_variable(V(k), np.asarray(velocity, dtype=np.float64))
        graph.add_variable(B(k), zero)
    graph.add_factor(velocity_prior(0, velocities[0], c))
    graph.add_factor(bias_prior(0, c))
    intervals = uncovered = 0
    for n, (a, b) in enumerate(zip(keys[:-1], keys[1:], strict=True), start=1):
        pim = preintegrate(track, float(stamps[a]), float(stamps[b]), params, zero)
        if pim is not None:
            graph.add_factor(imu_factor(a, b, pim))
            intervals += 1
            continue
        uncovered += 1  # keep V(b) and B(b) determined: a free velocity, a loose bias step
        free = gtsam.noiseModel.Isotropic.Sigma(3, _UNKNOWN_VELOCITY)
        graph.add_factor(gtsam.PriorFactorVector(V(b), np.asarray(velocities[n]), free))
        step = gtsam.noiseModel.Isotropic.Sigma(6, _GAP_BIAS_SIGMA)
        graph.add_factor(gtsam.BetweenFactorConstantBias(B(a), B(b), zero, step))
    return ImuInGraph(len(track), keys, intervals, uncovered, float(gravity))
