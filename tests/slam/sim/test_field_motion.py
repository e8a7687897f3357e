"""The field options of the simulator: hillside, vibration, spot turns, odd serpentines."""

from __future__ import annotations

import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from slam.sim.config import SimConfig
from slam.sim.drives import build_path, corridor_y
from slam.sim.imu import Imu
from slam.sim.raycast import cast
from slam.sim.scene import PANEL, RAIL, Scene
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


def test_hillside_tables_rise_with_the_ground_along_the_row() -> None:
    """Each table follows the grade: its low edge stays about 0.8 m above the ground at both
    ends, and its poles stay long, on a 6% slope as on the gentle default."""
    for terrain in ("flat", "hillside"):
        scene = Scene(SimConfig.model_validate({"ground": {"terrain": terrain}}))
        park = scene.config.park
        for row in scene.rows:
            tables = np.arange(row.table_x0.size)
            for x in (row.table_x0, row.table_x1):
                edge = scene.panel_z(row, tables, x, np.full(x.size, row.y_low))
                ground = scene.height(np.c_[x, np.full(x.size, row.y_low)], rough=False)
                assert np.all(np.abs(edge - ground - park.low_edge) < 0.2), terrain
            for line, y in enumerate(row.pole_lines):
                top = scene.panel_z(row, row.pole_table, row.pole_x, np.full(row.pole_x.size, y))
                assert np.min(top - row.pole_ground[line]) > 0.7, terrain
    assert np.mean([r.table_grade for r in scene.rows]) == pytest.approx(0.06, abs=0.01)


def test_rays_meet_the_graded_tables_where_they_stand() -> None:
    """Rays straight down onto both ends of every table of a hillside row meet its panel, and rays
    straight up under a pole line meet the rail's underside."""
    config = SimConfig.model_validate(
        {"ground": {"terrain": "hillside"}, "vegetation": {"level": "none"}}
    )
    scene = Scene(config)
    row, park = scene.rows[2], config.park
    tables = np.repeat(np.arange(row.table_x0.size), 2)
    x = np.c_[row.table_x0 + 0.5, row.table_x1 - 0.5].ravel()  # beside the end poles
    y = np.full(x.size, row.y)
    panel = scene.panel_z(row, tables, x, y)
    rail_y = np.full(x.size, row.pole_lines[1])
    rail_bottom = scene.panel_z(row, tables, x, rail_y) - 0.05 - 2 * park.rail_radius
    above = np.c_[x, y, panel + 5.0]
    below = np.c_[x, rail_y, scene.height(np.c_[x, rail_y]) + 0.3]
    origins = np.r_[above, below]
    down, up = np.tile([0.0, 0.0, -1.0], (x.size, 1)), np.tile([0.0, 0.0, 1.0], (x.size, 1))
    rng = np.random.default_rng(0)
    hits = cast(scene, origins, np.arange(2 * x.size), np.r_[down, up], 0.0, rng, 100.0)
    assert np.all(hits.cls == np.r_[np.full(x.size, PANEL), np.full(x.size, RAIL)])
    np.testing.assert_allclose(hits.t[: x.size], 5.0, atol=1e-6)
    np.testing.assert_allclose(hits.t[x.size :], rail_bottom - below[:, 2], atol=1e-3)


def test_hillside_keys_given_in_the_config_win() -> None:
    ground = SimConfig.model_validate({"ground": {"terrain": "hillside", "slope_x": 0.1}}).ground
    assert (ground.slope_x, ground.slope_y, ground.undulation) == (0.1, 0.04, 0.3)


def test_the_vehicle_pitches_up_the_hillside() -> None:
    traj = trajectory(ground={"terrain": "hillside"}, drive={"seconds": 40.0})
    t = np.arange(10.0, 40.0, 0.1)  # heading east, uphill
    nose = traj.rotation(t).apply([1.0, 0.0, 0.0])
    assert np.mean(nose[:, 2]) == pytest.approx(0.06, abs=0.02)


def test_the_wheels_roll_forward_on_a_cross_slope_never_sideways() -> None:
    """On a grade along and across the row the sensor moves along its own x axis: a body axis
    projected along the ground's normal would slip sideways by grade-along x grade-across."""
    traj = trajectory(ground={"terrain": "hillside", "undulation": 0.0}, drive={"seconds": 40.0})
    t = np.arange(10.0, 40.0, 0.1)
    velocity = traj.rotation(t).inv().apply(traj.velocity(t))  # in the sensor's frame
    sideways = velocity[:, 1] / velocity[:, 0]
    assert np.max(np.abs(sideways)) < 2e-4  # the projection slipped by 2.4e-3


def test_the_steering_wobble_fades_in_without_a_gyro_spike() -> None:
    """Driving straight off the start, the true yaw rate stays that of a gentle wobble (about
    3.3 deg/s once it has grown in, a little more while it grows in over the first 3 m)."""
    traj = trajectory(drive={"seconds": 12.0})
    imu = Imu(traj.config.imu, np.random.default_rng(0))
    t = np.arange(0.0, 10.0, 1 / 400)
    yaw_rate = np.rad2deg(np.abs(imu.true_measurements(traj, t)[0][:, 2]))
    assert traj.distance(10.0) > 4.0  # past the fade-in's 3 m
    assert yaw_rate.max() < 7.0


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


def test_the_sensor_stands_still_in_its_travel_while_spinning() -> None:
    """A spot-turn serpentine covers its straights and headland crossings; the wheels' travel on
    the spins adds to the path's length, not to the sensor's way."""
    traj = spot_serpentine()
    ways = sum(seg.length for seg in traj.path.segments if not seg.spin)
    spins = sum(seg.length for seg in traj.path.segments if seg.spin)
    assert spins > 4.0
    assert traj.travelled(0.0, traj.duration) == pytest.approx(ways, rel=0.005)
    t = np.arange(0.0, traj.duration, 0.01)
    spinning = np.flatnonzero(np.abs(traj.angular_velocity(t)[:, 2]) > 0.3)
    assert traj.travelled(t[spinning[0]], t[spinning[0] + 50]) < 0.01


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


AXLE = [-0.5, 0.0, -1.0]  # a zero-turn mower's drive wheels: 0.5 m behind, 1 m below the LiDAR


def test_a_spin_about_the_axle_swings_the_sensor_on_a_circle() -> None:
    """On flat ground the axle stands still in a spin, and the sensor circles it at 0.5 m, at its
    height, turned as a sensor spinning about itself would be."""
    flat = {"slope_x": 0.0, "slope_y": 0.0, "undulation": 0.0}
    swung, in_place = (
        trajectory(
            park=SHORT_PARK,
            ground=flat,
            drive={"scenario": "serpentine", "turn": "spot", "wobble": 0.0, "pivot": pivot},
        )
        for pivot in (AXLE, None)
    )
    path = swung.path
    spin = next(i for i, seg in enumerate(path.segments) if seg.spin)
    start, end = path.bounds()[spin : spin + 2]
    t = np.arange(0.0, swung.duration, 0.01)
    during = t[(swung.distance(t) > start + 0.01) & (swung.distance(t) < end - 0.01)]
    centre = np.tile(path.segments[spin].start, (during.size, 1))
    assert during.size > 100
    np.testing.assert_allclose(in_place.position(during)[:, :2], centre, atol=1e-6)
    assert (swung.rotation(during).inv() * in_place.rotation(during)).magnitude().max() < 1e-9
    # 0.5 m ahead of the axle at the same height: on a circle of 0.5 m about it
    ahead = swung.position(during) - in_place.position(during)
    heading = swung.rotation(during).apply([0.5, 0.0, 0.0])
    np.testing.assert_allclose(ahead, heading, atol=1e-4)  # the sensor stays ahead of the axle


@pytest.mark.parametrize(
    "drive",
    [{"vibration": 0.02, "seconds": 60.0}, {}, {"vibration": 0.02, "pivot": AXLE}],
    ids=["spin-on-rough-ground", "spin", "spin-about-the-axle-on-rough-ground"],
)
def test_noise_free_imu_reproduces_the_motion(drive: dict) -> None:
    """The gyro integrated over a spin (and a shaking stretch) gives the trajectory's rotation;
    the accelerometer its velocity, and that its position."""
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
        accel = (traj.rotation(mid).apply(force) + GRAVITY) * dt
        vels = vel + np.cumsum(accel, axis=0)
        moved = ((vels - accel / 2) * dt).sum(axis=0)  # the midpoint velocity of each interval
        t1 = t0 + 4000 * dt
        assert (rot.inv() * traj.rotation(t1)).magnitude() < 1e-3
        end = traj.point_velocity_and_acceleration(np.array([t1]), imu.offset)[0][0]
        assert np.linalg.norm(vels[-1] - end) < 1e-3
        at_imu = traj.position(np.array([t0, t1])) + traj.rotation([t0, t1]).apply(imu.offset)
        assert np.linalg.norm(moved - (at_imu[1] - at_imu[0])) < 1e-3
