"""The field options of the simulator: hillside, vibration, spot turns, odd serpentines."""

from __future__ import annotations

import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from slam.sim.config import SimConfig
from slam.sim.drives import build_path, corridor_y
from slam.sim.imu import Imu
from slam.sim.scene import Scene
from slam.sim.trajectory import GRAVITY, Trajectory
from slam.sim.vibration import Vibration

SHORT_PARK = {"row_length": 20}


def trajectory(**sections) -> Trajectory:
    config = SimConfig.model_validate(sections)
    return Trajectory(config, Scene(config))


def spot_serpentine(**drive) -> Trajectory:
    return trajectory(
        park=SHORT_PARK,
        drive={"scenario": "serpentine", "corridors": 3, "turn": "spot", **drive},
    )


def test_hillside_rises_along_and_across_the_rows_and_the_tables_with_it() -> None:
    def grade(terrain: str) -> tuple[np.ndarray, Scene]:
        scene = Scene(SimConfig.model_validate({"ground": {"terrain": terrain}}))
        xy = np.random.default_rng(0).uniform([0, 0], [140, 25], (4000, 2))
        fit, *_ = np.linalg.lstsq(np.c_[xy, np.ones(len(xy))], scene.height(xy), rcond=None)
        return fit[:2], scene

    flat, _ = grade("flat")
    hill, scene = grade("hillside")
    assert flat == pytest.approx([0.01, 0.02], abs=0.01)
    assert hill == pytest.approx([0.06, 0.04], abs=0.01)
    row = scene.rows[2]
    centres = (row.table_x0 + row.table_x1) / 2
    assert np.polyfit(centres, row.table_base, 1)[0] == pytest.approx(0.06, abs=0.01)
    pole_xy = np.c_[row.pole_x, np.full(row.pole_x.size, row.pole_lines[0])]
    np.testing.assert_allclose(row.pole_ground[0], scene.height(pole_xy))


def test_hillside_keys_given_in_the_config_win() -> None:
    ground = SimConfig.model_validate({"ground": {"terrain": "hillside", "slope_x": 0.1}}).ground
    assert (ground.slope_x, ground.slope_y, ground.undulation) == (0.1, 0.04, 0.3)


def test_the_vehicle_pitches_up_the_hillside() -> None:
    traj = trajectory(ground={"terrain": "hillside"}, drive={"seconds": 40.0})
    t = np.arange(10.0, 40.0, 0.1)  # heading east, uphill
    nose = traj.rotation(t).apply([1.0, 0.0, 0.0])
    assert np.mean(nose[:, 2]) == pytest.approx(0.06, abs=0.02)


def _vibration_pair() -> tuple[Trajectory, Trajectory]:
    drive = {"seconds": 20.0}
    return trajectory(drive=drive), trajectory(drive={**drive, "vibration": 0.02})


def test_vibration_shakes_roll_and_pitch_at_3_to_7_hz_and_bounces() -> None:
    calm, shaken = _vibration_pair()
    imu = Imu(shaken.config.imu, np.random.default_rng(0))
    t = np.arange(8.0, 18.0, 1 / 200)  # cruising
    gyro = imu.true_measurements(shaken, t)[0][:, :2] - imu.true_measurements(calm, t)[0][:, :2]
    power = np.abs(np.fft.rfft(gyro * np.hanning(t.size)[:, None], axis=0)) ** 2
    freq = np.fft.rfftfreq(t.size, 1 / 200)
    band = (freq >= 2.8) & (freq <= 7.2)
    assert power[band].sum() > 0.95 * power.sum()
    assert np.abs(gyro).max() > 0.2  # rad/s: 0.02 rad at 3-7 Hz
    angle = (calm.rotation(t).inv() * shaken.rotation(t)).magnitude()
    assert 0.005 < angle.max() <= 0.02 * np.sqrt(2) + 1e-6
    bounce = np.abs(shaken.position(t)[:, 2] - calm.position(t)[:, 2])
    assert 0.002 < bounce.max() < 0.011
    still = np.arange(0.0, shaken.config.drive.standstill - 0.2, 1 / 200)
    assert np.abs(imu.true_measurements(shaken, still)[0]).max() < 1e-6  # at rest: still


def test_the_splines_carry_the_vibration_between_their_knots() -> None:
    """At the IMU's times, between the knots, the body rate is the designed shaking's (so the
    knots are dense enough for 7 Hz)."""
    calm, shaken = _vibration_pair()
    t = np.arange(8.0, 12.0, 1 / 200) + 1 / 800
    vibration = Vibration(0.02, shaken.config.seed)
    cruising = np.ones(t.size)  # full shaking
    roll, pitch, _ = vibration.at(t, cruising)
    h = 1e-5
    rates = (vibration.at(t + h, cruising) - vibration.at(t - h, cruising)) / (2 * h)
    zero = np.zeros(t.size)
    rx, ry = (
        Rotation.from_rotvec(np.c_[roll, zero, zero]),
        Rotation.from_rotvec(np.c_[zero, pitch, zero]),
    )
    expected = (
        (rx * ry).inv().apply(calm.angular_velocity(t))
        + ry.inv().apply(np.c_[rates[0], zero, zero])
        + np.c_[zero, rates[1], zero]
    )
    assert np.abs(shaken.angular_velocity(t) - expected).max() < 1e-5


def test_spot_turn_spins_in_place_smoothly() -> None:
    traj = spot_serpentine()
    t = np.arange(0.0, traj.duration, 0.002)
    v = traj.velocity(t)
    speed = np.linalg.norm(v[:, :2], axis=1)
    yaw_rate = np.rad2deg(np.abs(traj.angular_velocity(t)[:, 2]))
    spinning = (speed < 0.01) & (yaw_rate > 30)
    assert spinning.sum() * 0.002 > 6 * 1.0  # six spins, each a second or more at > 30 deg/s
    assert yaw_rate.max() <= 61.0
    assert np.abs(np.diff(v, axis=0)).max() < 0.002  # velocity continuous: < 1 m/s^2
    angular_acc = np.abs(traj.angular_acceleration(t)[:, 2])
    assert angular_acc.max() < 2.5  # rad/s^2: the smoothstep ramp peaks at 2


def test_spot_turns_wobble_only_along_the_corridors() -> None:
    wobbly, straight = spot_serpentine(), spot_serpentine(wobble=0.0)
    t = np.arange(0.0, wobbly.duration, 0.01)
    apart = np.linalg.norm(wobbly.position(t) - straight.position(t), axis=1)
    heading = wobbly.rotation(t).apply([1.0, 0.0, 0.0])
    across = np.abs(heading[:, 0]) < 0.5  # heading north or south: crossing a headland
    spinning = np.abs(wobbly.angular_velocity(t)[:, 2]) > 0.3
    assert apart.max() > 0.05
    assert apart[across | spinning].max() < 1e-6


@pytest.mark.parametrize("turn", ["uturn", "spot"])
def test_odd_serpentine_returns_westwards_over_the_start(turn: str) -> None:
    config = SimConfig.model_validate(
        {"park": SHORT_PARK, "drive": {"scenario": "serpentine", "corridors": 3, "turn": turn}}
    )
    path = build_path(config)
    s = np.linspace(0, path.length, 20000)
    xy, heading, _ = path.at(s)
    for corridor in (2, 3, 4):
        assert np.any(np.abs(xy[:, 1] - corridor_y(config, corridor)) < 0.01)
    assert np.cos(heading[-1]) == pytest.approx(-1.0)
    late = s > path.length * 0.8
    assert np.linalg.norm(xy[late] - xy[0], axis=1).min() < 1.0
    assert xy[-1, 0] < config.drive.start_x  # past the start
    assert np.abs(np.diff(np.unwrap(heading))).max() < 0.05  # no kinks


@pytest.mark.parametrize(
    "drive",
    [{"vibration": 0.02, "seconds": 60.0}, {}],
    ids=["spin-on-rough-ground", "spin"],
)
def test_noise_free_imu_reproduces_the_motion(drive: dict) -> None:
    """The gyro integrated over a spin (and a shaking stretch) gives the trajectory's rotation;
    the accelerometer its velocity."""
    traj = spot_serpentine(**drive)
    imu = Imu(traj.config.imu, np.random.default_rng(0))
    t = np.arange(0.0, traj.duration, 0.01)
    peak = t[np.argmax(np.abs(traj.angular_velocity(t)[:, 2]))]
    dt = 1e-3
    for t0 in (peak - 2.0, 12.0):
        mid = t0 + dt * (np.arange(4000) + 0.5)
        gyro, force = imu.true_measurements(traj, mid)
        rot = traj.rotation(t0)
        vel = traj.point_velocity_and_acceleration(np.array([t0]), imu.offset)[0][0]
        for step in Rotation.from_rotvec(gyro * dt):
            rot = rot * step
        vel = vel + ((traj.rotation(mid).apply(force) + GRAVITY) * dt).sum(axis=0)
        t1 = t0 + 4000 * dt
        assert (rot.inv() * traj.rotation(t1)).magnitude() < 1e-3
        end = traj.point_velocity_and_acceleration(np.array([t1]), imu.offset)[0][0]
        assert np.linalg.norm(vel - end) < 1e-3
