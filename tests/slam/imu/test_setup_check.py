"""The set-up checks on a synthetic drive: the gyro given in a frame turned from the LiDAR's, its
stamps shifted; the checks must name the turn and the shift."""

from __future__ import annotations

import tracemalloc

import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from slam.geometry.axis_rotations import AXIS_ALIGNED, angle_between, format_quaternion
from slam.imu.accel_fit import AccelFit
from slam.imu.gyro_attitude import GyroAttitude
from slam.imu.setup_check import check_gravity, check_setup
from slam.imu.time_offset import apply_imu_time_offset, estimate_time_offset
from slam.io.records import ImuSample, Scan
from tests.slam.imu.synthetic_motion import Motion, synthetic_motion

HALF_TURN_Z = Rotation.from_euler("z", 180, degrees=True)
QUARTER_TURN_X = Rotation.from_euler("x", 90, degrees=True)
IDENTITY = Rotation.identity()
DOWN = np.array([0.0, 0.0, -1.0])  # gravity in the registered poses' frame


@pytest.fixture(scope="module")
def rough() -> Motion:
    return synthetic_motion(wobble=0.03)


@pytest.fixture(scope="module")
def flat() -> Motion:
    return synthetic_motion(wobble=0.0)


def checked(motion: Motion, mounted: Rotation, configured: Rotation, shift: float = 0.0):
    """The checks on `motion` with the gyro read in an IMU frame that `mounted` turns into the
    LiDAR frame, its stamps `shift` seconds late."""
    return check_setup(
        motion.scan_stamps,
        motion.poses(),
        motion.imu_stamps + shift,
        mounted.inv().apply(motion.gyro),
        mounted.inv().apply(motion.accel),
        None,
        None,
        configured,
        down=DOWN,
    )


@pytest.mark.parametrize("mounted", [HALF_TURN_Z, QUARTER_TURN_X], ids=["180z", "90x"])
def test_a_wrong_rotation_is_named_with_the_one_that_fits(rough: Motion, mounted: Rotation) -> None:
    check = checked(rough, mounted, IDENTITY)
    assert check.rotation.verdict == "does not fit"
    assert angle_between(check.rotation.fitting, mounted) < 1e-6  # snapped onto it
    assert angle_between(check.rotation.fit.rotation, mounted) < 1.0
    q = format_quaternion(mounted)
    assert check.warnings() == [
        f"input.imu_rotation [0, 0, 0, 1] does not fit: the gyro fits {q} "
        f"({'180° about z' if mounted is HALF_TURN_Z else '90° about x'}); "
        f"set input.imu_rotation: {q}"
    ]


def test_the_right_rotation_fits(rough: Motion) -> None:
    check = checked(rough, HALF_TURN_Z, HALF_TURN_Z)
    assert check.rotation.verdict == "fits"
    assert check.warnings() == []


def test_on_flat_ground_the_accelerometer_tells_a_half_turn_about_the_vertical(
    flat: Motion,
) -> None:
    """Turns about the vertical alone leave the gyro blind to it; the stops and starts do not."""
    check = checked(flat, HALF_TURN_Z, IDENTITY)
    assert check.rotation.verdict == "not enough excitation"
    assert check.accel.verdict == "does not fit"
    assert angle_between(check.accel.fit.rotation, HALF_TURN_Z) < 1e-6
    assert check.warnings() == [
        "input.imu_rotation [0, 0, 0, 1] does not fit: the accelerometer against the registered "
        "motion fits [0, 0, 1, 0] (180° about z); set input.imu_rotation: [0, 0, 1, 0]"
    ]


@pytest.mark.parametrize("mounted", [HALF_TURN_Z, QUARTER_TURN_X], ids=["180z", "90x"])
def test_the_accelerometer_finds_the_mounting_even_where_the_gyro_misleads(
    rough: Motion, mounted: Rotation
) -> None:
    """A registration that followed a wrong gyro halfway loses the roll and pitch wobble; the
    translation, the scan geometry's, still tells the mounting."""
    yaw = rough.registered.as_euler("ZYX")[:, 0]
    levelled = Motion(
        rough.scan_stamps,
        Rotation.from_euler("z", yaw[:, None]),
        rough.imu_stamps,
        rough.gyro,
        rough.positions,
        rough.accel,
    )
    check = checked(levelled, mounted, IDENTITY)
    assert check.accel.verdict == "does not fit"
    assert angle_between(check.accel.fit.rotation, mounted) < 1e-6
    assert check.accel.fit.configured_residual > 5 * check.accel.fit.residual
    assert check.warnings()[0].startswith("input.imu_rotation [0, 0, 0, 1] does not fit")


def test_standing_still_the_accelerometer_has_no_verdict(flat: Motion) -> None:
    still = Motion(
        flat.scan_stamps,
        flat.registered[:1] * Rotation.identity(len(flat.scan_stamps)),
        flat.imu_stamps,
        flat.gyro,
        np.zeros_like(flat.positions),
        np.tile([0.0, 0.0, 9.81], (len(flat.imu_stamps), 1))
        + np.random.default_rng(2).normal(0.0, 0.02, flat.accel.shape),
    )
    check = checked(still, HALF_TURN_Z, IDENTITY)
    assert check.accel.verdict == "not enough excitation"


def test_flat_ground_still_tells_where_the_vertical_is(flat: Motion) -> None:
    check = checked(flat, QUARTER_TURN_X, IDENTITY)
    assert check.rotation.verdict == "does not fit"
    assert angle_between(check.rotation.fitting, QUARTER_TURN_X) < 1e-6


@pytest.mark.parametrize("shift", [0.015, -0.04])
def test_the_time_offset_is_estimated_to_a_millisecond(rough: Motion, shift: float) -> None:
    check = checked(rough, QUARTER_TURN_X, QUARTER_TURN_X, shift)
    assert check.time_offset.estimate == pytest.approx(-shift, abs=1e-3)
    assert check.time_offset.consistent
    assert check.rotation.verdict == "fits"  # fitted at the estimated offset
    [line] = check.warnings()
    assert line.startswith("the IMU's clock and the LiDAR's disagree")
    ms = float(line.split("moved by ")[1].split(" ms")[0])
    assert ms == pytest.approx(-1e3 * shift, abs=1.0)
    value = float(line.split("input.advanced.imu_time_offset: ")[1].split(")")[0])
    assert value == pytest.approx(-shift, abs=1e-3)


def test_a_wrong_rotation_is_the_one_line_before_the_offset(rough: Motion) -> None:
    check = checked(rough, QUARTER_TURN_X, IDENTITY, 0.015)
    assert check.rotation.verdict == "does not fit"  # fitted at the estimated offset
    [line] = check.warnings()
    assert line.startswith("input.imu_rotation [0, 0, 0, 1] does not fit")


def test_a_configured_offset_counts_towards_the_estimate(rough: Motion) -> None:
    gyro = QUARTER_TURN_X.inv().apply(rough.gyro)
    accel = QUARTER_TURN_X.inv().apply(rough.accel)
    stamps = rough.imu_stamps + 0.015 - 0.012  # 15 ms late, 12 ms of it configured
    check = check_setup(
        rough.scan_stamps, rough.poses(), stamps, gyro, accel, None, None, QUARTER_TURN_X, -0.012
    )
    assert check.time_offset.estimate == pytest.approx(-0.015, abs=1e-3)
    assert check.warnings() == []  # 3 ms left: not worth a line


def test_standing_still_gives_no_verdict_and_no_offset(flat: Motion) -> None:
    rng = np.random.default_rng(1)
    jitter = Rotation.from_rotvec(rng.normal(0.0, 7e-4, (len(flat.scan_stamps), 3)))
    noise = rng.normal(0.0, 3e-3, flat.gyro.shape)
    accel = np.tile([0.0, 0.0, 9.81], (len(flat.imu_stamps), 1)) + 3 * noise
    still = Motion(flat.scan_stamps, jitter, flat.imu_stamps, noise, 0 * flat.positions, accel)
    check = checked(still, QUARTER_TURN_X, IDENTITY)
    assert check.rotation.verdict == "not enough excitation"
    assert check.time_offset.estimate is None
    assert check.warnings() == []


def ground_scan(tilt: Rotation, seed: int = 0) -> np.ndarray:
    """Points of a sensor 1 m above flat ground, the sensor tilted by `tilt`: the ground and
    grass on it, a panel and a wall, in the sensor frame."""
    rng = np.random.default_rng(seed)
    xy = rng.uniform(-15, 15, (6000, 2))
    ground = np.c_[xy, np.full(len(xy), -1.0) + rng.normal(0, 0.01, len(xy))]
    grass = ground[:2000] + np.c_[np.zeros((2000, 2)), rng.uniform(0, 0.4, 2000)]
    panel = np.c_[
        rng.uniform(2, 8, (800, 1)), rng.uniform(3, 5, (800, 1)), rng.uniform(-0.2, 0.6, (800, 1))
    ]
    world = np.concatenate([ground, grass, panel])
    return tilt.inv().apply(world)


def test_gravity_against_the_ground() -> None:
    slope = Rotation.from_euler("y", 4, degrees=True)  # the vehicle stands on a 7 % grade
    points = ground_scan(IDENTITY)  # the sensor sits level on it
    gravity_true = slope.inv().apply([0.0, 0.0, -1.0])  # in the sensor frame
    fits = check_gravity(gravity_true, points, IDENTITY)
    assert fits.verdict == "fits" and fits.tilt == pytest.approx(4.0, abs=0.5)
    # an IMU mounted turned 90 degrees about x, configured as the identity
    reading = QUARTER_TURN_X.inv().apply(gravity_true)
    wrong = check_gravity(reading, points, IDENTITY)
    assert wrong.verdict == "does not fit" and wrong.tilt == pytest.approx(90, abs=1)
    assert angle_between(wrong.fitting, QUARTER_TURN_X) < 1e-6


def test_gravity_speaks_where_the_gyro_cannot(flat: Motion) -> None:
    points = ground_scan(IDENTITY)
    reading = QUARTER_TURN_X.inv().apply([0.0, 0.0, -1.0])
    check = check_setup(
        flat.scan_stamps[:10],
        flat.poses()[:10],
        flat.imu_stamps,
        flat.gyro,
        flat.accel,
        reading,
        points,
        IDENTITY,
    )
    assert check.rotation.verdict == "too short"
    assert check.warnings() == [
        "input.imu_rotation [0, 0, 0, 1] does not fit: its gravity is 90° off the ground under "
        "the first scan, which fits [0.7071, 0, 0, 0.7071] (90° about x); set "
        "input.imu_rotation: [0.7071, 0, 0, 0.7071], then run again: the turn about the "
        "vertical is not known yet (gravity does not see it, and the accelerometer is judged on "
        "a registration this rotation broke)"
    ]


def test_halves_that_disagree_keep_the_offset_off_the_console(rough: Motion) -> None:
    """A clock that jumps by 15 ms halfway: neither offset fits the whole drive."""
    jump = np.where(rough.imu_stamps < rough.imu_stamps[-1] / 2, 0.015, 0.0)
    stamps = rough.imu_stamps + jump
    keep = np.r_[True, np.diff(stamps) > 0]  # the samples the jump overlaps are dropped
    gyro = QUARTER_TURN_X.inv().apply(rough.gyro[keep])
    accel = QUARTER_TURN_X.inv().apply(rough.accel[keep])
    check = check_setup(
        rough.scan_stamps, rough.poses(), stamps[keep], gyro, accel, None, None, QUARTER_TURN_X
    )
    first, second = check.time_offset.halves
    assert first == pytest.approx(-0.015, abs=1e-3) and second == pytest.approx(0.0, abs=1e-3)
    assert not check.time_offset.consistent
    assert check.warnings() == []


def test_the_configured_offset_moves_imu_stamps_only() -> None:
    imu = ImuSample(10.0, np.zeros(3), np.array([0.0, 0.0, 9.8]))
    scan = Scan(10.0, np.zeros((1, 3)))
    moved = list(apply_imu_time_offset([imu, scan], -0.015))
    assert moved[0].stamp == pytest.approx(9.985) and moved[1].stamp == 10.0
    assert imu.stamp == 10.0  # the record read stays as it was


@pytest.mark.parametrize("misfit", [0.05, 2.3], ids=["trusted", "broken registration"])
def test_gravity_takes_the_accelerometers_turn_only_where_it_explains_the_motion(
    misfit: float,
) -> None:
    """The IMU turned 90 deg about x, configured as the identity. Every level mounting turns
    gravity onto the ground's normal; the accelerometer ranks them by the registered motion.
    Where even its best explains the motion only to metres a second, the wrong rotation broke
    that registration: gravity then names the smallest change and leaves the turn open."""
    points = ground_scan(IDENTITY)
    reading = QUARTER_TURN_X.inv().apply([0.0, 0.0, -1.0])
    liked = Rotation.from_euler("z", 90, degrees=True) * QUARTER_TURN_X  # level, turned
    residuals = np.full(len(AXIS_ALIGNED), misfit + 1.0)
    residuals[int(np.argmin([angle_between(c, liked) for c in AXIS_ALIGNED]))] = misfit
    accel = AccelFit(liked, misfit, misfit + 1.0, misfit + 1.0, 100, residuals)
    check = check_gravity(reading, points, IDENTITY, accel)
    assert check.verdict == "does not fit" and check.accel_misfit == pytest.approx(misfit)
    if misfit < 1.0:
        assert check.turn_known and angle_between(check.fitting, liked) < 1e-6
    else:
        assert not check.turn_known and angle_between(check.fitting, QUARTER_TURN_X) < 1e-6


def test_the_time_offset_search_holds_no_array_of_every_offset_and_scan() -> None:
    """The 51 trial offsets are tried one at a time: an hour's scans at every offset at once
    would need gigabytes of rotations."""
    motion = synthetic_motion(seconds=200.0)
    attitude = GyroAttitude(motion.imu_stamps + 0.015, motion.gyro)
    tracemalloc.start()
    try:
        found = estimate_time_offset(motion.scan_stamps, motion.registered, attitude, IDENTITY)
        peak = tracemalloc.get_traced_memory()[1]
    finally:
        tracemalloc.stop()
    assert found.estimate == pytest.approx(-0.015, abs=1e-3)
    assert peak < 2500 * len(motion.scan_stamps)  # bytes; all offsets at once: 5,500 a scan
