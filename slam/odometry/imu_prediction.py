"""The IMU's guess of the next scan's motion, for registration and deskewing: the rotation
integrated from the gyro, the translation from a velocity that the accelerometer carries and
the registration corrects.

A mower turning at a row end or bouncing over a rut changes its rotation faster than a
constant-velocity model follows; the gyro sees it. A MEMS gyro's bias (a few mrad/s) would cost
more than a turn gains, so it is tracked: the registered rotations, averaged over BIAS_TIME,
tell the gyro how far off it reads.

The velocity: taking the last registered step as the next one (constant velocity) carries every
slip of the registration on into the following scans, and where the scan says little along a
row (a filter that kept only panels and poles) each scan then slips on from the last: half a
metre in 1.5 s after a row end on the simulated serpentine. The accelerometer knows the vehicle
did not speed up. So the velocity is integrated from the accelerometer (gravity from the first
scan, in the odometry frame) and only pulled towards the registered motion over VELOCITY_TIME;
the accelerometer's bias (in its own frame: it shows once a turn parts it from the tilt that the
levelling took it for) and a slowly varying acceleration offset (the odometry's tilt) are learnt
from the same residual, critically damped.
"""

from __future__ import annotations

from collections.abc import Callable

import gtsam
import numpy as np
from scipy.spatial.transform import Rotation

from slam.config import SlamConfig
from slam.imu.gyro_attitude import GyroAttitude
from slam.imu.preintegration import (
    STANDARD_GRAVITY,
    ImuTrack,
    configured_extrinsic,
    imu_params,
    local_gravity,
    preintegrate,
)

# Time constants of the predictor's tracking, not tuning per vehicle: each is set by what it
# averages out against what it must follow.
# s: registered rotations averaged into the gyro bias; a hundred scans average out the
# registration's rotation jitter (about 0.7 mrad a scan), and a MEMS bias drifts over minutes
BIAS_TIME = 10.0
# s: the lag with which the velocity follows the registered motion; ten scans, so one scan's slip
# moves it by a tenth, while a mower takes seconds to change its speed
VELOCITY_TIME = 1.0
# s: the acceleration offset's; the velocity and the offset form a second-order loop, critically
# damped (no overshoot) at four times the velocity's time constant
OFFSET_TIME = 4.0 * VELOCITY_TIME


class ImuMotionPrediction:
    def __init__(self, track: ImuTrack, config: SlamConfig) -> None:
        self.track = track
        self.config = config
        extrinsic = configured_extrinsic(config)
        self.to_imu = extrinsic[:3, :3].T  # LiDAR-frame rates into the IMU frame
        # the preintegrated deltas leave gravity out; it is added in the odometry frame
        self.params = imu_params(config.imu.advanced, extrinsic, STANDARD_GRAVITY)
        self.gyro_bias = np.zeros(3)  # IMU frame, rad/s
        self.accel_bias = np.zeros(3)  # IMU frame, m/s^2
        self.bias = gtsam.imuBias.ConstantBias()
        self.gravity: np.ndarray | None = None  # odometry frame, m/s^2
        self.velocity: np.ndarray | None = None  # odometry frame, m/s, at the last pose
        self.offset = np.zeros(3)  # odometry frame, m/s^2: what the accelerometer misreads
        self._cached: tuple[float, float, gtsam.PreintegratedCombinedMeasurements | None] | None
        self._cached = None

    def level(self, down: np.ndarray | None, stamp: float) -> None:
        """Gravity from the first scan (unit vector in its frame, which is the odometry frame),
        its magnitude imu.advanced.gravity or the accelerometer's readings just before."""
        if down is None:
            return
        g = local_gravity(
            self.track, stamp - self.config.input.advanced.gravity_window, self.config
        )
        self.gravity = g * np.asarray(down, dtype=np.float64)

    def update(self, t0: float, t1: float, pose0: np.ndarray, pose1: np.ndarray) -> None:
        """Learn from a registered step, the poses (4x4, odometry frame) at t0 and t1: the gyro
        bias from its rotation, the velocity, the accelerometer's bias and the acceleration
        offset from its translation."""
        if t1 <= t0:
            return
        dt = t1 - t0
        moved = pose1[:3, 3] - pose0[:3, 3]
        pim = self._preintegrated(t0, t1)
        if pim is None or self.gravity is None:
            self.velocity = None  # nothing to carry it across: start again from the steps
        elif self.velocity is None:
            self.velocity = moved / dt
        else:
            rotation = pose0[:3, :3]
            acceleration = self._gravity() + self.offset
            predicted = self.velocity * dt + 0.5 * acceleration * dt**2 + rotation @ pim.deltaPij()
            residual = (moved - predicted) / dt  # m/s: what the registration says we missed
            self.velocity = (
                self.velocity
                + acceleration * dt
                + rotation @ pim.deltaVij()
                + min(1.0, dt / VELOCITY_TIME) * residual
            )
            gain = dt / (VELOCITY_TIME * OFFSET_TIME)
            self.offset = self.offset + gain * residual
            # the bias shows only once the vehicle has turned: the levelling took it for tilt
            turned = np.eye(3) - pose1[:3, :3]
            self.accel_bias = self.accel_bias + gain * self.to_imu @ turned.T @ residual
        if pim is not None:
            self._learn_gyro_bias(pim, np.linalg.inv(pose0) @ pose1, dt)

    def predict(
        self,
        t0: float,
        t1: float,
        pose0: np.ndarray,
        last_step: np.ndarray | None,
        last_dt: float,
    ) -> np.ndarray | None:
        """The sensor's motion from t0 (pose `pose0`, odometry frame) to t1 (4x4, in its frame at
        t0), or None where the IMU does not cover the interval; `last_step` took `last_dt`
        seconds (the translation until the accelerometer's velocity is known; None before any
        step: no translation)."""
        if t1 <= t0:
            return None
        pim = self._preintegrated(t0, t1)
        if pim is None:
            return None
        dt = t1 - t0
        motion = np.eye(4)
        motion[:3, :3] = pim.deltaRij().matrix()
        if self.velocity is None or self.gravity is None:
            if last_step is not None and last_dt > 0:
                motion[:3, 3] = last_step[:3, 3] * dt / last_dt
        else:
            acceleration = self._gravity() + self.offset
            moved = self.velocity * dt + 0.5 * acceleration * dt**2
            motion[:3, 3] = pose0[:3, :3].T @ moved + pim.deltaPij()
        return motion

    def turning(self, reference: float) -> Callable[[np.ndarray], np.ndarray] | None:
        """The gyro's rotations from the sensor frame at given instants into the frame at
        `reference` (bias-corrected, integrated by the trapezoid rule: a rate held until the
        next sample would lag the motion by half a sample period), for deskewing; None where the
        IMU does not reach `reference` or has no sample before it."""
        stamps = self.track.stamps
        if len(stamps) < 2 or stamps[-1] < reference or stamps[0] >= reference:
            return None

        def rotations(instants: np.ndarray) -> np.ndarray:
            start = float(min(instants.min(), reference))
            lo = min(max(int(np.searchsorted(stamps, start, side="right")) - 1, 0), len(stamps) - 2)
            hi = max(int(np.searchsorted(stamps, reference, side="left")), lo + 1)
            rates = (self.track.gyro[lo : hi + 1] - self.gyro_bias) @ self.to_imu  # LiDAR frame
            attitude = GyroAttitude(stamps[lo : hi + 1], rates)
            at_reference, _ = attitude.at(np.array([reference]))
            at_instants, _ = attitude.at(np.clip(instants, start, reference))
            return (at_reference.inv() * at_instants).as_matrix()

        return rotations

    def _learn_gyro_bias(
        self, pim: gtsam.PreintegratedCombinedMeasurements, registered: np.ndarray, dt: float
    ) -> None:
        residual = Rotation.from_matrix(registered[:3, :3].T @ pim.deltaRij().matrix())
        rate = self.to_imu @ residual.as_rotvec() / dt  # what the bias still adds
        self.gyro_bias = self.gyro_bias + min(1.0, dt / BIAS_TIME) * rate
        self.bias = gtsam.imuBias.ConstantBias(self.accel_bias, self.gyro_bias)

    def _gravity(self) -> np.ndarray:
        """Gravity in the odometry frame: the levelling measured it with the accelerometer's
        bias in, which the preintegration now takes out."""
        assert self.gravity is not None
        return self.gravity + self.to_imu.T @ self.accel_bias

    def _preintegrated(
        self, t0: float, t1: float
    ) -> gtsam.PreintegratedCombinedMeasurements | None:
        """The interval's preintegration with the current bias, once for predict and update."""
        if self._cached is None or self._cached[:2] != (t0, t1):
            self._cached = (t0, t1, preintegrate(self.track, t0, t1, self.params, self.bias))
        return self._cached[2]
