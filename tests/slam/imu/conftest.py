"""The simulated drive the IMU's graph tests share (built once per session)."""

from __future__ import annotations

import pytest

from tests.slam.imu.simulated_drive import Drive, simulated_drive


@pytest.fixture(scope="session")
def drive() -> Drive:
    return simulated_drive()
