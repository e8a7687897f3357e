"""The true motion of the vehicle: smooth in position and orientation, with exact derivatives.

Distance along the path follows a speed profile (standstill, smooth start, slower in turns); a small
steering wobble moves the vehicle off the centre line; roll and pitch follow the terrain under the
wheels. Splines through a dense sampling give positions, velocities, accelerations, orientations and
body rates that agree with each other, which is what the IMU and LiDAR models need.

The path's point is the LiDAR itself, or, with `drive.pivot`, the point the vehicle turns and
tilts about (a zero-turn mower's drive-wheel midpoint): the splines then follow that point, and the
LiDAR is rigidly attached to it, so that a spin swings the sensor on a circle and the shaking sways
it about the ground.
"""

from __future__ import annotations

from collections.abc import Callable

import numpy as np
from scipy.interpolate import CubicSpline
from scipy.spatial.transform import Rotation, RotationSpline

from slam.sim.config import SimConfig
from slam.sim.drives import Path, build_path
from slam.sim.scene import Scene
from slam.sim.smoothstep import smoothstep, smoothstep_slope
from slam.sim.stop_and_go import StopAndGo
from slam.sim.vibration import Vibration

SAMPLE_RATE = 100.0  # Hz of the sampling the splines pass through
SHAKEN_SAMPLE_RATE = 400.0  # Hz when the vehicle vibrates: enough knots for 7 Hz shaking
GRAVITY = np.array([0.0, 0.0, -9.80665])


def _speed_profile(
    config: SimConfig, path_length: float, curvature_of, duration: float
) -> tuple[np.ndarray, np.ndarray]:
    """Distance travelled on a fine time grid: a target speed smoothed by two first-order lags."""
    drive = config.drive
    dt = 0.01
    t = np.arange(0.0, duration + 5 * dt, dt)
    s = np.zeros(t.size)
    v1 = v2 = 0.0
    tau = 0.8  # s, each lag: the vehicle reaches its speed in about 3 s
    for i in range(1, t.size):
        moving = t[i] >= drive.standstill and s[i - 1] < path_length - 0.05
        if moving:
            curv = abs(curvature_of(s[i - 1] + 1.0))  # look a metre ahead
            target = drive.turn_speed if curv > 1e-6 else drive.speed
            remaining = path_length - s[i - 1]
            target = min(target, max(0.0, np.sqrt(2 * 0.3 * remaining)))  # brake at the end
        else:
            target = 0.0
        v1 += (target - v1) * dt / tau
        v2 += (v1 - v2) * dt / tau
        s[i] = s[i - 1] + v2 * dt
    return t, s


def _smooth_distance(
    config: SimConfig, path: Path
) -> tuple[Callable[[np.ndarray], np.ndarray], float]:
    """Distance along the path as a function of time, and the drive's duration, for a vehicle
    that slows down in turns and never stops before the end."""
    drive = config.drive
    grid = np.arange(0.0, path.length + 2.0, 0.05)
    grid_curvature = path.at(grid)[2]

    def curvature_of(s: float) -> float:
        return float(grid_curvature[min(int(s / 0.05), grid.size - 1)])

    nominal = drive.standstill + path.length / drive.turn_speed + 10.0
    duration = drive.seconds if drive.seconds is not None else nominal
    t_fine, s_fine = _speed_profile(config, path.length, curvature_of, duration + 1.0)
    if drive.seconds is None:  # the whole scenario: until the vehicle has stopped at its end
        done = np.flatnonzero(s_fine >= path.length - 0.06)
        duration = float(t_fine[done[0]] + 1.0) if done.size else float(t_fine[-1] - 1.0)
    return CubicSpline(t_fine, s_fine), duration


def _stopping_distance(
    config: SimConfig, path: Path
) -> tuple[Callable[[np.ndarray], np.ndarray], float]:
    """The same for a zero-turn mower, which stops before and after every spin."""
    profile = StopAndGo(config.drive, path)
    seconds = config.drive.seconds
    return profile.distance, seconds if seconds is not None else profile.end + 1.0


class Trajectory:
    """Pose of the LiDAR in the world (ENU) frame as a function of time."""

    _arm: np.ndarray | None  # the LiDAR in the pivot's frame; None: the path moves the LiDAR

    def __init__(self, config: SimConfig, scene: Scene) -> None:
        self.config = config
        path = build_path(config)
        self.path = path
        drive = config.drive
        distance_at, duration = (
            _stopping_distance(config, path)
            if drive.turn == "spot"
            else _smooth_distance(config, path)
        )
        self.duration = duration
        rate = SAMPLE_RATE if drive.vibration == 0 else SHAKEN_SAMPLE_RATE
        t = np.arange(0.0, duration + 1.0 + 1e-9, 1.0 / rate)
        s = distance_at(t)
        xy, heading, _ = path.at(s)
        # Steering wobble: a lateral offset that grows in smoothly over the first 3 m, so that the
        # heading and the yaw rate stay continuous (a zero-turn mower
        # wobbles along the straights only, none while it spins or crosses a headland).
        if drive.turn == "spot":
            ramp, dramp = path.corridor_window(s, 3.0)
        else:
            ramp = smoothstep(s / 3.0)
            dramp = smoothstep_slope(s / 3.0) / 3.0
        k = 2 * np.pi / drive.wobble_period
        lateral = drive.wobble * ramp * np.sin(k * s)
        dlat_ds = drive.wobble * (dramp * np.sin(k * s) + ramp * k * np.cos(k * s))
        left = np.c_[-np.sin(heading), np.cos(heading)]
        xy = xy + lateral[:, None] * left
        yaw = heading + np.arctan(np.clip(dlat_ds, -0.5, 0.5))
        # Terrain under the wheels: the mean normal over a 1.0 m × 0.6 m footprint.
        forward = np.c_[np.cos(yaw), np.sin(yaw)]
        side = np.c_[-np.sin(yaw), np.cos(yaw)]
        normals = np.zeros((t.size, 3))
        for a, b in ((0.5, 0.3), (0.5, -0.3), (-0.5, 0.3), (-0.5, -0.3)):
            g = scene.gradient(xy + a * forward + b * side, rough=False)
            normals += np.c_[-g, np.ones(t.size)]
        normals /= np.linalg.norm(normals, axis=1, keepdims=True)
        # The wheels roll along the surface above the path: forward is the path's direction
        # lifted onto the tangent plane, (f, grade . f), which is orthogonal to the normal. (Its
        # projection along the normal would turn it by grade-along times grade-across, 2.4 mrad on
        # a 6%/4% hillside: a mower slipping sideways.)
        grade = -normals[:, :2] / normals[:, 2:]
        x_axis = np.c_[forward, np.einsum("ij,ij->i", grade, forward)]
        x_axis /= np.linalg.norm(x_axis, axis=1, keepdims=True)
        y_axis = np.cross(normals, x_axis)
        rot = Rotation.from_matrix(np.stack([x_axis, y_axis, normals], axis=-1))  # body to world
        ground = scene.height(xy, rough=False)
        self._arm = None if drive.pivot is None else -np.asarray(drive.pivot, dtype=np.float64)
        lift = config.lidar.mount_height + (0.0 if drive.pivot is None else drive.pivot[2])
        pos = np.c_[xy, ground] + lift * normals  # of the LiDAR, or of the pivot
        # The way the sensor covers, its vibration left out: chords at the knots; zero on a spin
        # unless the sensor sits off the pivot.
        way = pos if self._arm is None else pos + rot.apply(self._arm)
        self._travelled = np.r_[0.0, np.cumsum(np.linalg.norm(np.diff(way, axis=0), axis=1))]
        if drive.vibration > 0:
            roll, pitch, bounce = Vibration(drive.vibration, config.seed).at(t, np.gradient(s, t))
            rot = rot * Rotation.from_rotvec(np.c_[roll, np.zeros(t.size), np.zeros(t.size)])
            rot = rot * Rotation.from_rotvec(np.c_[np.zeros(t.size), pitch, np.zeros(t.size)])
            pos = pos + bounce[:, None] * normals
        self.times = t
        self._pos = CubicSpline(t, pos, axis=0)
        self._rot = RotationSpline(t, rot)
        self.distance = CubicSpline(t, s)

    def travelled(self, t0: float, t1: float) -> float:
        """Distance (m) the sensor covers between t0 and t1, without the vibration's bounce;
        unlike the path's distance it stands still while the mower spins in place (or swings on a
        circle about the pivot)."""
        return float(np.diff(np.interp([t0, t1], self.times, self._travelled))[0])

    # positions, velocities and accelerations of the LiDAR in the world frame
    def position(self, t: np.ndarray | float) -> np.ndarray:
        if self._arm is None:
            return self._pos(t)
        return self._pos(t) + self.rotation(t).apply(self._arm)

    def velocity(self, t: np.ndarray | float) -> np.ndarray:
        if self._arm is None:
            return self._pos(t, 1)
        return self.point_velocity_and_acceleration(t, np.zeros(3))[0]

    def acceleration(self, t: np.ndarray | float) -> np.ndarray:
        if self._arm is None:
            return self._pos(t, 2)
        return self.point_velocity_and_acceleration(t, np.zeros(3))[1]

    def rotation(self, t: np.ndarray | float) -> Rotation:
        """Orientation of the LiDAR frame (body to world)."""
        return self._rot(t)

    def angular_velocity(self, t: np.ndarray | float) -> np.ndarray:
        """Body-frame angular rate (rad/s)."""
        return self._rot(t, 1)

    def angular_acceleration(self, t: np.ndarray | float) -> np.ndarray:
        return self._rot(t, 2)

    def point_velocity_and_acceleration(
        self, t: np.ndarray, offset: np.ndarray
    ) -> tuple[np.ndarray, np.ndarray]:
        """World velocity and acceleration of a point rigidly attached at `offset` (body frame)."""
        R = self.rotation(t)
        w = self.angular_velocity(t)
        dw = self.angular_acceleration(t)
        arm = offset if self._arm is None else self._arm + offset  # from the splines' point
        r = np.broadcast_to(arm, w.shape)
        v = self._pos(t, 1) + R.apply(np.cross(w, r))
        a = self._pos(t, 2) + R.apply(np.cross(dw, r) + np.cross(w, np.cross(w, r)))
        return v, a
