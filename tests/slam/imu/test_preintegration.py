"""IMU factors against the simulator: preintegrated simulated IMU must reproduce the true LiDAR
motion, honour the extrinsic, and pin down what degenerate odometry cannot."""

from __future__ import annotations

from dataclasses import replace

import gtsam
import numpy as np
import pytest
from gtsam.symbol_shorthand import B, V, X
from scipy.spatial.transform import Rotation

from slam.config import SlamConfig
from slam.config.imu import ImuAdvanced
from slam.graph.placement import level_transform
from slam.graph.solve import FrontEnd, solve
from slam.imu.preintegration import (
    STANDARD_GRAVITY,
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
from tests.slam.imu.simulated_drive import EPOCH, SECONDS, Drive, track_of


def params_for(drive: Drive, imu_to_lidar: np.ndarray | None = None):
    if imu_to_lidar is None:
        imu_to_lidar = imu_extrinsic((0.0, 0.0, 0.0, 1.0), drive.config.imu.offset)
    return imu_params(ImuAdvanced(), imu_to_lidar, STANDARD_GRAVITY)


def prediction_error(
    drive: Drive, pim, t0: float, t1: float, bias: gtsam.imuBias.ConstantBias
) -> tuple[float, float]:
    """Position (m) and rotation (deg) error of the IMU prediction from the truth at t0."""
    start = gtsam.NavState(gtsam.Pose3(drive.pose(t0)), drive.velocity(t0))
    predicted = pim.predict(start, bias).pose()
    error = gtsam.Pose3(drive.pose(t1)).between(predicted)
    angle = np.degrees(np.linalg.norm(gtsam.Rot3.Logmap(error.rotation())))
    return float(np.linalg.norm(error.translation())), float(angle)


# standstill, setting off, straight with wobble, entering and inside the turn; off the sample grid
STARTS = [1.0023, 3.4017, 20.0031, 35.5009, 44.0041]


@pytest.mark.parametrize("start", STARTS)
def test_one_second_of_imu_predicts_the_true_pose(drive: Drive, start: float) -> None:
    t0, t1 = EPOCH + start, EPOCH + start + 1.0
    bias = drive.bias(t0)
    pim = preintegrate(drive.track, t0, t1, params_for(drive), bias)
    assert pim is not None
    assert pim.deltaTij() == pytest.approx(1.0, abs=1e-6)
    position, angle = prediction_error(drive, pim, t0, t1, bias)
    assert position < 0.05
    assert angle < 0.2


def test_preintegration_chains_without_overlap_or_gap(drive: Drive) -> None:
    t0, tm, t1 = EPOCH + 20.0031, EPOCH + 20.4412, EPOCH + 21.0077
    params, bias = params_for(drive), drive.bias(t0)
    start = gtsam.NavState(gtsam.Pose3(drive.pose(t0)), drive.velocity(t0))
    whole = preintegrate(drive.track, t0, t1, params, bias).predict(start, bias)
    middle = preintegrate(drive.track, t0, tm, params, bias).predict(start, bias)
    chained = preintegrate(drive.track, tm, t1, params, bias).predict(middle, bias)
    assert np.linalg.norm(chained.position() - whole.position()) < 1e-5
    assert np.linalg.norm(chained.velocity() - whole.velocity()) < 1e-5


def test_the_imu_rotation_is_honoured(drive: Drive) -> None:
    to_lidar = Rotation.from_euler("xyz", [180.0, 0.0, 90.0], degrees=True)
    to_imu = to_lidar.inv()
    rotated = [
        replace(
            s,
            angular_velocity=to_imu.apply(s.angular_velocity),
            linear_acceleration=to_imu.apply(s.linear_acceleration),
        )
        for s in drive.samples
    ]
    track = track_of(rotated)
    extrinsic = imu_extrinsic(tuple(to_lidar.as_quat()), drive.config.imu.offset)
    for start in STARTS:
        t0, t1 = EPOCH + start, EPOCH + start + 1.0
        accel, gyro = drive.biases[int(start)]
        bias = gtsam.imuBias.ConstantBias(to_imu.apply(accel), to_imu.apply(gyro))  # IMU frame
        pim = preintegrate(track, t0, t1, params_for(drive, extrinsic), bias)
        position, angle = prediction_error(drive, pim, t0, t1, bias)
        assert position < 0.05
        assert angle < 0.2
        ignored = preintegrate(track, t0, t1, params_for(drive), bias)
        assert prediction_error(drive, ignored, t0, t1, bias)[0] > 1.0


def test_the_factor_is_consistent_at_the_truth_and_rejects_a_wrong_pose(drive: Drive) -> None:
    for start in STARTS:
        t0, t1 = EPOCH + start, EPOCH + start + 1.0
        bias = drive.bias(t0)
        factor = imu_factor(0, 1, preintegrate(drive.track, t0, t1, params_for(drive), bias))
        values = gtsam.Values()
        values.insert(X(0), gtsam.Pose3(drive.pose(t0)))
        values.insert(V(0), drive.velocity(t0))
        values.insert(B(0), bias)
        values.insert(V(1), drive.velocity(t1))
        values.insert(B(1), bias)

        def chi2(offset: float, values=values, t1=t1, factor=factor) -> float:
            shift = gtsam.Pose3(gtsam.Rot3(), np.array([offset, 0.0, 0.0]))
            if values.exists(X(1)):
                values.erase(X(1))
            values.insert(X(1), gtsam.Pose3(drive.pose(t1)).compose(shift))
            return 2.0 * factor.error(values)

        assert chi2(0.0) < 30.0  # 15 dof
        assert chi2(0.05) > 30.0  # the noise model is not absurdly loose
        assert chi2(0.5) > 1000.0


def test_imu_factors_recover_positions_along_a_degenerate_row(drive: Drive) -> None:
    """RTK-like fixes at both ends of a 5 s stretch, odometry blind along the row (body x) in
    between: the IMU interpolates to centimetres, odometry alone wanders by decimetres."""
    stamps = EPOCH + np.arange(2.0, 7.0 + 1e-9, 0.1)  # from standstill into the row
    n = stamps.size
    truth = np.stack([drive.pose(t) for t in stamps])
    rng = np.random.default_rng(7)
    true_noise = np.array([2e-4, 2e-4, 2e-4, 0.15, 0.01, 0.01])  # rotation, then translation
    model = gtsam.noiseModel.Diagonal.Sigmas(np.array([2e-4, 2e-4, 2e-4, 1.0, 0.01, 0.01]))
    steps = [
        gtsam.Pose3(truth[k])
        .between(gtsam.Pose3(truth[k + 1]))
        .compose(gtsam.Pose3.Expmap(rng.normal(0.0, 1.0, 6) * true_noise))
        for k in range(n - 1)
    ]
    config = ImuAdvanced()
    gravity = measured_gravity(drive.track, EPOCH, SlamConfig().input.advanced.gravity_window)
    params = imu_params(config, imu_extrinsic((0, 0, 0, 1), drive.config.imu.offset), gravity)

    def solve(with_imu: bool) -> np.ndarray:
        graph, values = gtsam.NonlinearFactorGraph(), gtsam.Values()
        fix = gtsam.noiseModel.Diagonal.Sigmas(np.array([1e-3] * 3 + [0.01] * 3))
        graph.add(gtsam.PriorFactorPose3(X(0), gtsam.Pose3(truth[0]), fix))
        graph.add(gtsam.PriorFactorPose3(X(n - 1), gtsam.Pose3(truth[-1]), fix))
        pose = gtsam.Pose3(truth[0])
        chained = []
        for k in range(n):
            values.insert(X(k), pose)
            chained.append(pose.matrix())
            if k < n - 1:
                graph.add(gtsam.BetweenFactorPose3(X(k), X(k + 1), steps[k], model))
                pose = pose.compose(steps[k])
        if with_imu:
            graph.add(velocity_prior(0, np.zeros(3), config))  # standing still at the start
            graph.add(bias_prior(0, config))
            for k, velocity in enumerate(initial_velocities(np.stack(chained), stamps)):
                values.insert(V(k), velocity)
                values.insert(B(k), gtsam.imuBias.ConstantBias())
            zero = gtsam.imuBias.ConstantBias()
            for k in range(n - 1):
                graph.add(
                    imu_factor(
                        k, k + 1, preintegrate(drive.track, *stamps[k : k + 2], params, zero)
                    )
                )
        result = gtsam.LevenbergMarquardtOptimizer(graph, values).optimize()
        return np.stack([result.atPose3(X(k)).translation() for k in range(n)]) - truth[:, :3, 3]

    odometry_only, with_imu = solve(False), solve(True)
    assert np.abs(odometry_only[:, 0]).max() > 0.3
    assert np.abs(with_imu[:, 0]).max() < 0.1
    assert np.abs(with_imu).max() < 0.1


def test_preintegrate_refuses_intervals_the_imu_does_not_cover(drive: Drive) -> None:
    params, bias = params_for(drive), gtsam.imuBias.ConstantBias()
    first, last = drive.track.stamps[0], drive.track.stamps[-1]
    assert preintegrate(drive.track, first - 1.0, first + 0.5, params, bias) is None
    assert preintegrate(drive.track, last - 0.5, last + 1.0, params, bias) is None
    assert preintegrate(ImuTrack(), first, first + 0.5, params, bias) is None
    assert preintegrate(drive.track, last - 0.5, last + 0.005, params, bias) is not None

    def without(lo: float, hi: float) -> ImuTrack:
        return track_of([s for s in drive.samples if not lo <= s.stamp - EPOCH < hi])

    gap = without(10.0, 10.1)  # 20 samples missing
    assert preintegrate(gap, EPOCH + 9.9, EPOCH + 10.3, params, bias) is None
    assert preintegrate(gap, EPOCH + 9.5, EPOCH + 9.98, params, bias) is not None
    short = without(10.0, 10.015)  # 3 samples missing: held over
    pim = preintegrate(short, EPOCH + 9.9, EPOCH + 10.3, params, bias)
    assert pim is not None and pim.deltaTij() == pytest.approx(0.4, abs=1e-6)


def test_measured_gravity(drive: Drive) -> None:
    window = 2.0  # standstill
    still = [s for s in drive.samples if s.stamp < EPOCH + window]
    force = np.mean([s.linear_acceleration for s in still], axis=0)
    g = measured_gravity(drive.track, EPOCH, window)
    assert g == pytest.approx(9.81, abs=0.05)
    assert g == pytest.approx(np.linalg.norm(force), abs=1e-9)  # bias included, on purpose

    def scaled(factor: float) -> ImuTrack:
        return track_of(
            [replace(s, linear_acceleration=s.linear_acceleration * factor) for s in still]
        )

    assert measured_gravity(scaled(1.01), EPOCH, window) == pytest.approx(1.01 * g, rel=1e-9)
    assert measured_gravity(scaled(1 / 9.81), EPOCH, window) == STANDARD_GRAVITY  # in g
    assert measured_gravity(drive.track, EPOCH, 0.02) == STANDARD_GRAVITY  # 4 samples
    assert measured_gravity(drive.track, EPOCH + SECONDS + 1, window) == STANDARD_GRAVITY


@pytest.mark.parametrize("look_every", [0, 37])
def test_track_sorts_out_of_order_samples_and_drops_repeats(drive: Drive, look_every: int) -> None:
    """Neighbours swapped and readings re-sent, with or without look-ups while streaming."""
    ordered = drive.samples[:3000]
    shuffled = list(ordered)
    rng = np.random.default_rng(1)
    for k in rng.choice(len(shuffled) - 1, 400, replace=False):  # swap neighbours
        shuffled[k], shuffled[k + 1] = shuffled[k + 1], shuffled[k]
    stream = []
    for k, sample in enumerate(shuffled):
        stream.append(sample)
        if k % 50 == 3:  # re-sent a little later: the first reading stays
            stream.append(replace(shuffled[k - 2], angular_velocity=np.full(3, 9.0)))
    track = ImuTrack()
    for k, sample in enumerate(stream):
        track.add(sample)
        if look_every and k % look_every == 0:
            assert np.all(np.diff(track.stamps) > 0)
    assert len(track) == len(ordered)
    np.testing.assert_array_equal(track.stamps, [s.stamp for s in ordered])
    np.testing.assert_array_equal(track.gyro, [s.angular_velocity for s in ordered])
    np.testing.assert_array_equal(track.accel, [s.linear_acceleration for s in ordered])
    assert track.period == pytest.approx(1.0 / drive.config.imu.rate_hz, rel=1e-4)


def test_initial_velocities_by_central_differences(drive: Drive) -> None:
    stamps = EPOCH + np.sort(np.r_[np.arange(30.0, 45.0, 0.1), 37.03])  # the turn, uneven
    poses = np.stack([drive.pose(t) for t in stamps])
    velocities = initial_velocities(poses, stamps)
    truth = np.stack([drive.velocity(t) for t in stamps])
    assert np.abs(velocities - truth)[1:-1].max() < 0.01
    assert np.abs(velocities - truth).max() < 0.05
    assert initial_velocities(poses[:1], stamps[:1]).shape == (1, 3)


def test_params_carry_the_extrinsic_and_gravity() -> None:
    extrinsic = imu_extrinsic((0.0, 0.0, np.sin(0.3), np.cos(0.3)), (0.1, -0.2, 0.3))
    params = imu_params(ImuAdvanced(), extrinsic, 9.79)
    np.testing.assert_allclose(params.getBodyPSensor().matrix(), extrinsic, atol=1e-12)
    np.testing.assert_allclose(params.n_gravity, [0.0, 0.0, -9.79])
    np.testing.assert_allclose(
        np.diag(params.getGyroscopeCovariance()), ImuAdvanced().gyro_noise ** 2
    )


def test_config_defaults_cover_the_ouster_imu() -> None:
    config = ImuAdvanced()
    assert config.gyro_noise >= 2.6e-4 and config.accel_noise >= 2.3e-3  # ICM-20948 datasheet
    with pytest.raises(ValueError):
        ImuAdvanced.model_validate({"gyro_nosie": 1e-3})


def test_priors_weigh_by_the_configured_sigmas() -> None:
    config = ImuAdvanced()
    values = gtsam.Values()
    values.insert(V(4), np.array([1.0, 2.0, 3.0 + config.velocity_sigma]))
    assert 2.0 * velocity_prior(4, np.array([1.0, 2.0, 3.0]), config).error(values) == (
        pytest.approx(1.0)
    )
    for accel, gyro in (
        ([config.accel_bias_sigma, 0, 0], [0, 0, 0]),
        ([0] * 3, [0, 0, config.gyro_bias_sigma]),
    ):
        values.insert(
            B(4), gtsam.imuBias.ConstantBias(np.array(accel, float), np.array(gyro, float))
        )
        assert 2.0 * bias_prior(4, config).error(values) == pytest.approx(1.0)
        values.erase(B(4))


def test_imu_factors_level_the_map_despite_a_biased_accelerometer(drive: Drive) -> None:
    """The map is first levelled by the mean specific force, which holds the accelerometer's
    bias (here 0.1 m/s^2 sideways, ~0.6 deg of tilt). With IMU factors the first pose's tilt is
    left to them: over a drive with a turn they tell bias from tilt, so the solved map is level
    and the trajectory does not climb along the drive; pinned, it would keep the tilt."""
    bias = np.array([0.06, -0.08, 0.0])
    biased = track_of([replace(s, linear_acceleration=s.linear_acceleration + bias)
                       for s in drive.samples])  # fmt: skip
    stamps = EPOCH + np.arange(0.5, SECONDS - 0.5, 0.1)
    truth = np.stack([drive.pose(t) for t in stamps])
    rng = np.random.default_rng(5)
    odometry = []
    for pose in truth:  # the first pose's frame, jittered by a few mm and tenths of a mrad
        jitter = gtsam.Pose3.Expmap(np.r_[rng.normal(0, 2e-4, 3), rng.normal(0, 3e-3, 3)])
        odometry.append((gtsam.Pose3(np.linalg.inv(truth[0]) @ pose) * jitter).matrix())
    odometry[0] = np.eye(4)
    recent = biased.accel[(biased.stamps >= stamps[0] - 0.5) & (biased.stamps <= stamps[0])]
    down = -recent.mean(axis=0)
    front = FrontEnd(stamps, np.stack(odometry), [None] * len(stamps), [], [],
                     down / np.linalg.norm(down), biased)  # fmt: skip
    config = SlamConfig.model_validate(
        {
            "imu": {"enabled": True, "translation": list(drive.config.imu.offset)},
            "loops": {"enabled": False},
            "gnss": {"enabled": False},
        }
    )
    poses = solve(front, config).poses

    def tilt(estimate: np.ndarray, true: np.ndarray) -> float:
        """Angle (rad) between the body-frame gravity of two poses."""
        a, b = estimate[:3, :3].T @ [0, 0, -1.0], true[:3, :3].T @ [0, 0, -1.0]
        return float(np.arccos(np.clip(a @ b, -1.0, 1.0)))

    levelled_by_bias = tilt(level_transform(front.gravity), truth[0])
    assert levelled_by_bias > 0.008  # what the biased mean gives
    assert tilt(poses[0], truth[0]) < 0.25 * levelled_by_bias
    climb = (poses[:, 2, 3] - poses[0, 2, 3]) - (truth[:, 2, 3] - truth[0, 2, 3])
    assert np.abs(climb).max() < 0.05
