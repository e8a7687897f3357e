"""A short simulated serpentine and its IMU, for the tests of the IMU's factors in the graph."""

from __future__ import annotations

from dataclasses import dataclass

import gtsam
import numpy as np

from slam.imu.preintegration import ImuTrack
from slam.io.records import ImuSample
from slam.sim.config import SimConfig
from slam.sim.imu import Imu
from slam.sim.scene import Scene
from slam.sim.trajectory import Trajectory

EPOCH = 1.7e9  # bag-like stamps, so that float precision is exercised
SECONDS = 50


@dataclass
class Drive:
    """A short serpentine (standstill 0-3 s, straight, a turn from ~35 s) and its IMU."""

    trajectory: Trajectory
    config: SimConfig
    samples: list[ImuSample]
    track: ImuTrack
    biases: list[tuple[np.ndarray, np.ndarray]]  # (accel, gyro) at the start of each second

    def pose(self, t: float) -> np.ndarray:
        T = np.eye(4)
        T[:3, :3] = self.trajectory.rotation(t - EPOCH).as_matrix()
        T[:3, 3] = self.trajectory.position(t - EPOCH)
        return T

    def velocity(self, t: float) -> np.ndarray:
        return self.trajectory.velocity(t - EPOCH)

    def bias(self, t: float) -> gtsam.imuBias.ConstantBias:
        accel, gyro = self.biases[int(t - EPOCH)]
        return gtsam.imuBias.ConstantBias(accel, gyro)


def simulated_drive() -> Drive:
    config = SimConfig.model_validate(
        {
            "park": {"rows": 4, "row_length": 20.0},
            "drive": {"scenario": "serpentine", "corridors": 2, "corridor": 0, "seconds": SECONDS},
        }
    )
    trajectory = Trajectory(config, Scene(config))
    imu = Imu(config.imu, np.random.default_rng(3))
    rate = int(config.imu.rate_hz)
    times = np.arange(SECONDS * rate) / rate
    samples, biases = [], []
    for k in range(SECONDS):  # one second at a time, to know the drifting bias
        biases.append((imu.accel_bias.copy(), imu.gyro_bias.copy()))
        samples += imu.samples(trajectory, times[k * rate : (k + 1) * rate])
    for sample in samples:
        sample.stamp += EPOCH
    return Drive(trajectory, config, samples, track_of(samples), biases)


def track_of(samples: list[ImuSample]) -> ImuTrack:
    track = ImuTrack()
    for sample in samples:
        track.add(sample)
    return track
