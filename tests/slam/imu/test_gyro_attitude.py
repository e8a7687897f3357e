"""The gyro's integrated attitude: exact for a constant rate, the same as multiplying each
interval's rotation in turn, and interpolated between samples at the interval's rate."""

from __future__ import annotations

import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from slam.imu.gyro_attitude import GyroAttitude


def test_a_constant_rate_turns_by_rate_times_time() -> None:
    stamps = np.arange(0.0, 10.0, 0.005)
    rate = np.array([0.1, -0.2, 0.3])
    attitude = GyroAttitude(stamps, np.tile(rate, (len(stamps), 1)))
    times = np.array([0.0, 1.2345, 9.99])
    rotations, covered = attitude.at(times)
    expected = Rotation.from_rotvec(times[:, None] * rate)
    assert np.all(covered)
    assert np.max((rotations.inv() * expected).magnitude()) < 1e-12


def test_the_samples_multiply_in_turn_including_a_still_stretch() -> None:
    rng = np.random.default_rng(4)
    stamps = np.cumsum(rng.uniform(0.004, 0.006, 3000))
    gyro = rng.normal(0.0, 1.0, (3000, 3))
    gyro[1000:1200] = 0.0  # standing still: the small-angle branch
    gyro[2000:2010] = 1e-9
    attitude = GyroAttitude(stamps, gyro)
    rates = 0.5 * (gyro[:-1] + gyro[1:])
    steps = Rotation.from_rotvec(rates * np.diff(stamps)[:, None])
    expected = [Rotation.identity()]
    for step in steps:
        expected.append(expected[-1] * step)
    got, _ = attitude.at(stamps)
    errors = (got.inv() * Rotation.concatenate(expected)).magnitude()
    assert np.max(errors) < 1e-9


def test_between_samples_and_across_a_gap() -> None:
    stamps = np.r_[np.arange(0.0, 1.0, 0.01), np.arange(2.0, 3.0, 0.01)]  # a 1 s gap
    gyro = np.tile([0.0, 0.0, 0.5], (len(stamps), 1))
    attitude = GyroAttitude(stamps, gyro)
    rotations, covered = attitude.at(np.array([0.505, 1.5, 2.5, 3.5]))
    assert covered.tolist() == [True, False, True, False]
    assert rotations[0].as_rotvec()[2] == pytest.approx(0.5 * 0.505, abs=1e-12)
    assert attitude.covers(np.array([0.505, 1.5])).tolist() == [True, False]
