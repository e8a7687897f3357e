"""Preintegrated IMU factors between LiDAR poses: they carry velocity, and so position, across
stretches where scan matching cannot tell where along a row the vehicle is.

Nodes are X(i) (LiDAR pose in the gravity-levelled map frame), V(i) (world velocity of the LiDAR
origin) and B(i) (IMU bias, in the IMU frame: accelerometer, then gyro). GTSAM moves the
measurements from the IMU to the LiDAR frame through `body_P_sensor`.
"""

from __future__ import annotations

import gtsam
import numpy as np
from gtsam.symbol_shorthand import B, V, X
from scipy.spatial.transform import Rotation

from slam.config import SlamConfig
from slam.config.imu import ImuAdvanced
from slam.config.input import IDENTITY_ROTATION
from slam.io.records import ImuSample

STANDARD_GRAVITY = 9.80665
PLAUSIBLE_GRAVITY = (9.6, 10.0)  # m/s^2: Earth's 9.78..9.83 plus an accelerometer's scale error
MIN_GRAVITY_SAMPLES = 10
MAX_GAP_PERIODS = 5.0  # a longer gap between samples means the IMU does not cover the interval
_INITIAL_CAPACITY = 1024


class ImuTrack:
    """IMU samples kept as arrays of stamps, body rates and specific forces.

    Samples are appended one at a time while the input streams, into buffers that double when
    full (an hour at 200 Hz is 40 MB, at most twice that allocated). `freeze()`, which the
    accessors call, merges the samples added since the last call into stamp order and drops
    repeated stamps (the first reading stays), re-sorting only from the earliest new stamp on: a
    driver's occasional out-of-order message is harmless and interleaving adds with look-ups stays
    cheap.
    """

    def __init__(self) -> None:
        self._stamps = np.empty(_INITIAL_CAPACITY)
        self._values = np.empty((_INITIAL_CAPACITY, 6))  # gyro xyz, accel xyz
        self._size = 0
        self._frozen = 0  # samples [0, _frozen) are in order and unique

    def add(self, sample: ImuSample) -> None:
        if self._size == len(self._stamps):
            capacity = 2 * self._size
            self._stamps = np.resize(self._stamps, capacity)
            self._values = np.resize(self._values, (capacity, 6))
        self._stamps[self._size] = sample.stamp
        self._values[self._size, :3] = sample.angular_velocity
        self._values[self._size, 3:] = sample.linear_acceleration
        self._size += 1

    def freeze(self) -> None:
        """Merge the new samples into stamp order and drop repeated stamps."""
        if self._frozen == self._size:
            return
        stamps = self._stamps[: self._size]
        earliest = stamps[self._frozen :].min()
        lo = int(np.searchsorted(stamps[: self._frozen], earliest, side="left"))
        order = lo + np.argsort(stamps[lo:], kind="stable")  # kept samples stay ahead of repeats
        order = order[np.r_[True, np.diff(stamps[order]) > 0]]
        end = lo + order.size
        self._stamps[lo:end] = stamps[order]
        self._values[lo:end] = self._values[order]
        self._size = self._frozen = end

    def __len__(self) -> int:
        self.freeze()
        return self._size

    @property
    def stamps(self) -> np.ndarray:
        self.freeze()
        return self._stamps[: self._size]

    @property
    def gyro(self) -> np.ndarray:
        """(N, 3) rad/s in the IMU frame."""
        self.freeze()
        return self._values[: self._size, :3]

    @property
    def accel(self) -> np.ndarray:
        """(N, 3) m/s^2 specific force in the IMU frame."""
        self.freeze()
        return self._values[: self._size, 3:]

    @property
    def period(self) -> float:
        """Median spacing of the first thousand samples (s); NaN with fewer than two."""
        stamps = self.stamps[:1001]
        return float(np.median(np.diff(stamps))) if stamps.size > 1 else float("nan")


def measured_gravity(track: ImuTrack, t0: float, window: float) -> float:
    """Gravity as the norm of the mean specific force over [t0, t0 + window].

    The vector mean averages vibration out, while the attitude hardly changes in the first seconds;
    measuring it also absorbs the accelerometer's vertical bias and scale error. Falls back to
    standard gravity with too few samples or an implausible value (moving hard, wrong units).
    """
    stamps = track.stamps
    lo, hi = np.searchsorted(stamps, [t0, t0 + window], side="left")
    if hi - lo < MIN_GRAVITY_SAMPLES:
        return STANDARD_GRAVITY
    g = float(np.linalg.norm(track.accel[lo:hi].mean(axis=0)))
    return g if PLAUSIBLE_GRAVITY[0] <= g <= PLAUSIBLE_GRAVITY[1] else STANDARD_GRAVITY


def local_gravity(track: ImuTrack, t0: float, config: SlamConfig) -> float:
    """imu.advanced.gravity where it is set, else measured over input.advanced.gravity_window
    from t0: one magnitude for the factors and the prediction, which otherwise disagree by the
    accelerometer's scale error on every second of the drive."""
    if config.imu.advanced.gravity is not None:
        return config.imu.advanced.gravity
    return measured_gravity(track, t0, config.input.advanced.gravity_window)


def imu_extrinsic(
    rotation: tuple[float, float, float, float], translation: tuple[float, float, float]
) -> np.ndarray:
    """4x4 pose of the IMU in the LiDAR frame from a quaternion (x, y, z, w) and an origin."""
    pose = np.eye(4)
    pose[:3, :3] = Rotation.from_quat(rotation).as_matrix()
    pose[:3, 3] = translation
    return pose


def configured_extrinsic(config: SlamConfig) -> np.ndarray:
    """The IMU's pose in the LiDAR frame as configured: input.imu_rotation about imu.translation
    (aligned with the LiDAR and at its origin where unset), for the prediction and the factors alike."""
    return imu_extrinsic(
        config.input.imu_rotation or IDENTITY_ROTATION, config.imu.translation or (0.0, 0.0, 0.0)
    )


def imu_params(
    config: ImuAdvanced, imu_to_lidar: np.ndarray, gravity: float
) -> gtsam.PreintegrationCombinedParams:
    """Preintegration parameters with the LiDAR as the body and gravity along -z of the map.

    `imu_to_lidar` is the IMU's pose in the LiDAR frame. GTSAM's lever-arm correction leaves out
    the angular acceleration term, which is negligible for the centimetres inside an Ouster.
    """
    params = gtsam.PreintegrationCombinedParams.MakeSharedU(gravity)
    eye = np.eye(3)
    params.setGyroscopeCovariance(config.gyro_noise**2 * eye)
    params.setAccelerometerCovariance(config.accel_noise**2 * eye)
    params.setIntegrationCovariance(config.integration_sigma**2 * eye)
    params.setBiasOmegaCovariance(config.gyro_bias_walk**2 * eye)
    params.setBiasAccCovariance(config.accel_bias_walk**2 * eye)
    params.setBodyPSensor(gtsam.Pose3(np.asarray(imu_to_lidar, dtype=np.float64)))
    return params


def preintegrate(
    track: ImuTrack,
    t0: float,
    t1: float,
    params: gtsam.PreintegrationCombinedParams,
    bias: gtsam.imuBias.ConstantBias,
) -> gtsam.PreintegratedCombinedMeasurements | None:
    """The IMU's motion over exactly [t0, t1], or None where the samples do not cover it.

    Each sample stands for the interval between the midpoints to its neighbours (the midpoint
    rule, second-order accurate for smooth motion); the first and last used intervals are cut at
    t0 and t1, so consecutive intervals chain without overlap or gap. A gap of more than
    MAX_GAP_PERIODS sample periods, inside or at either end, means no coverage.
    """
    if t1 <= t0:
        raise ValueError(f"preintegrate: empty interval [{t0}, {t1}]")
    stamps = track.stamps
    n = len(stamps)
    if n < 2:
        return None
    first = max(int(np.searchsorted(stamps, t0, side="right")) - 1, 0)
    last = min(int(np.searchsorted(stamps, t1, side="left")), n - 1)
    used = stamps[first : last + 1]
    max_gap = MAX_GAP_PERIODS * track.period
    if used[0] - t0 > max_gap or t1 - used[-1] > max_gap or np.any(np.diff(used) > max_gap):
        return None
    edges = np.clip(np.r_[t0, 0.5 * (used[:-1] + used[1:]), t1], t0, t1)
    pim = gtsam.PreintegratedCombinedMeasurements(params, bias)
    accel, gyro = track.accel, track.gyro
    for k, dt in enumerate(np.diff(edges)):
        if dt > 0:
            pim.integrateMeasurement(accel[first + k], gyro[first + k], float(dt))
    return pim


def imu_factor(
    i: int, j: int, pim: gtsam.PreintegratedCombinedMeasurements
) -> gtsam.NonlinearFactor:
    """The preintegrated motion and the bias random walk from node i to node j."""
    return gtsam.CombinedImuFactor(X(i), V(i), X(j), V(j), B(i), B(j), pim)


def initial_velocities(poses: np.ndarray, stamps: np.ndarray) -> np.ndarray:
    """(N, 3) world velocities of the pose origins by central differences (one-sided at the
    ends), the initial values of V."""
    if len(stamps) < 2:
        return np.zeros((len(stamps), 3))
    return np.gradient(np.asarray(poses)[:, :3, 3], np.asarray(stamps, dtype=np.float64), axis=0)


def bias_prior(index: int, config: ImuAdvanced) -> gtsam.NonlinearFactor:
    """Zero-mean prior on B(index): the bias is otherwise only known up to what motion reveals."""
    sigmas = np.r_[np.full(3, config.accel_bias_sigma), np.full(3, config.gyro_bias_sigma)]
    noise = gtsam.noiseModel.Diagonal.Sigmas(sigmas)
    return gtsam.PriorFactorConstantBias(B(index), gtsam.imuBias.ConstantBias(), noise)


def velocity_prior(index: int, velocity: np.ndarray, config: ImuAdvanced) -> gtsam.NonlinearFactor:
    """Prior on V(index), to anchor the first velocity that the IMU factors then carry on."""
    noise = gtsam.noiseModel.Isotropic.Sigma(3, config.velocity_sigma)
    return gtsam.PriorFactorVector(V(index), np.asarray(velocity, dtype=np.float64), noise)
