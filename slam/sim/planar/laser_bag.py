"""A simulated 2D-LiDAR robot (the Scout Mini study's setup): LaserScan and wheel odometry in a
floor plan, written to a bag. Each ray is cast from the pose at its own time, some rays are
spurious returns (dust, reflections), some invalid (NaN, inf, beyond range), as real drivers
publish them."""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import numpy as np

from slam.io.bag_writer import BagFormat, BagWriter
from slam.planar.track import PlanarTrack, compose
from slam.sim.planar.floor_plan import FloorPlan, PlanarScanner


@dataclass
class LaserDrive:
    """Waypoints driven at a constant speed, turning on the spot at each one (a skid-steer
    robot's way), with `spin_rate` (rad/s) added to the heading throughout."""

    waypoints: np.ndarray  # (K, 2)
    speed: float = 0.5
    turn_rate: float = 1.0
    spin_rate: float = 0.0

    def track(self, rate: float = 200.0) -> PlanarTrack:
        w = np.asarray(self.waypoints, dtype=np.float64)
        heading = np.unwrap(np.arctan2(np.diff(w[:, 1]), np.diff(w[:, 0])))
        # knots: leave waypoint k at heading k, reach waypoint k + 1, turn to heading k + 1
        times, xs, ys, yaws = [0.0], [w[0, 0]], [w[0, 1]], [heading[0]]
        for k in range(len(heading)):
            times.append(times[-1] + np.linalg.norm(w[k + 1] - w[k]) / self.speed)
            xs.append(w[k + 1, 0]), ys.append(w[k + 1, 1]), yaws.append(heading[k])
            if k + 1 < len(heading):
                times.append(times[-1] + abs(heading[k + 1] - heading[k]) / self.turn_rate)
                xs.append(w[k + 1, 0]), ys.append(w[k + 1, 1]), yaws.append(heading[k + 1])
        t = np.arange(0.0, times[-1], 1.0 / rate)
        knots = np.array(times)
        x, y = np.interp(t, knots, xs), np.interp(t, knots, ys)
        yaw = np.interp(t, knots, yaws) + self.spin_rate * t
        return PlanarTrack(t, x, y, yaw)


def simulate_laser_bag(
    path: Path,
    plan: FloorPlan,
    drive: LaserDrive,
    scanner: PlanarScanner,
    seed: int = 0,
    scan_rate: float = 10.0,
    odom_rate: float = 50.0,
    spurious: float = 0.002,
    invalid: float = 0.01,
    fmt: BagFormat = "ros1",
    start: float = 1_700_000_000.0,
    laser_pose: np.ndarray | None = None,
) -> tuple[PlanarTrack, dict[str, int]]:
    """Write /scan (LaserScan) and /odom (exact odometry of the base) to `path`; the scanner sits
    at `laser_pose` (x, y, yaw) on the base (default: at its origin). Returns the base's true
    track (bag times) and how many rays were made spurious or invalid."""
    rng = np.random.default_rng(seed)
    track = drive.track()
    end = track.stamps[-1] - scanner.scan_time
    made = {"scans": 0, "spurious": 0, "invalid": 0}
    with BagWriter(path, fmt) as bag:
        for t in np.arange(0.0, track.stamps[-1], 1.0 / odom_rate):
            bag.write_odometry("/odom", start + t, track.pose_at(np.array([t]))[0])
        for t in np.arange(0.0, end, 1.0 / scan_rate):
            ray_times = t + np.arange(len(scanner.angles)) * scanner.time_increment
            poses = track.pose_at(ray_times)
            if laser_pose is not None:
                poses = compose(poses, np.asarray(laser_pose, dtype=np.float64))
            ranges = scanner.scan(plan, poses, rng)
            fake = rng.random(ranges.size) < spurious
            ranges[fake] = rng.uniform(scanner.range_min, 3.0, fake.sum())
            bad = rng.random(ranges.size) < invalid
            ranges[bad] = rng.choice([np.nan, np.inf, scanner.range_max + 5.0], bad.sum())
            made["scans"] += 1
            made["spurious"] += int((fake & ~bad).sum())
            made["invalid"] += int(bad.sum())
            bag.write_laserscan(
                "/scan",
                start + t,
                "base_link",
                angle_min=scanner.angle_min,
                angle_increment=scanner.increment,
                ranges=ranges,
                range_min=scanner.range_min,
                range_max=scanner.range_max,
                time_increment=scanner.time_increment,
                scan_time=scanner.scan_time,
            )
    return PlanarTrack(track.stamps + start, track.x, track.y, track.yaw), made
