"""Scan 0 is aligned again once the scans after it have built a map: matched alone against a
single swaying sweep, it would sit centimetres off the rest, and a known start pose (scan 0's)
would carry that offset and tilt into the whole trajectory."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

import slam.mapper
from slam.config import SlamConfig
from slam.io.open_source import open_source
from slam.mapper import Mapper


def _first_scan_gap(bag: Path) -> float:
    """How far scan 0's position lies from the median of scans 5-19 (all at a standstill)."""
    config = SlamConfig()
    config.gnss.enabled = False
    config.input.max_scans = 20
    with open_source([bag]) as source:
        poses = Mapper(config).front_end(source).odometry
    return float(np.linalg.norm(poses[0, :3, 3] - np.median(poses[5:, :3, 3], axis=0)))


def test_scan_zero_sits_with_the_scans_after_it(
    sim_row: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    realigned = _first_scan_gap(sim_row / "run.bag")
    monkeypatch.setattr(slam.mapper, "FIRST_SCAN_REALIGNED_AFTER", 10**9)
    as_matched = _first_scan_gap(sim_row / "run.bag")
    assert as_matched > 0.03  # the standstill in high vegetation shows the offset
    assert realigned < as_matched / 2
