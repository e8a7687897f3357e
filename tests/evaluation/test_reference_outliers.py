"""A GNSS reference passes the mapper's gate: garbage fixes are counted by reason, never compared
against, and never its origin."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pymap3d
import pytest
from typer.testing import CliRunner

from evaluation.reference import GnssReferenceConfig, gnss_reference
from slam.cli import app
from slam.errors import SlamError
from slam.geometry.trajectory import QUALITIES
from slam.gnss.gate import IMPOSSIBLE, UNREACHABLE
from tests.bagmaker import RawBag, fix_msg

ORIGIN = (48.30, 11.60, 480.0)


def write_fixes(path: Path, lla: np.ndarray) -> np.ndarray:
    """RTK-fixed fixes at 5 Hz from t = 100 s; returns their stamps."""
    stamps = 100.0 + 0.2 * np.arange(len(lla))
    with RawBag(path, "ros1") as bag:
        for t, (lat, lon, alt) in zip(stamps, lla, strict=True):
            msg = fix_msg(bag.ts, t, lat, lon, alt, 2, 1e-4)
            bag.write("/fix", "sensor_msgs/msg/NavSatFix", msg, t + 0.05)
    return stamps


def line_east(n: int = 50) -> tuple[np.ndarray, np.ndarray]:
    """ENU truth at 1 m/s east, and its fixes."""
    enu = np.c_[0.2 * np.arange(n), np.full(n, 0.5), np.full(n, 0.1)]
    return enu, np.array(pymap3d.enu2geodetic(*enu.T, *ORIGIN)).T


def test_garbage_is_counted_and_the_origin_agrees_with_the_others(tmp_path: Path) -> None:
    enu, lla = line_east()
    lla[0] = pymap3d.enu2geodetic(3e3, -2e3, 0.0, *ORIGIN)  # a bad first fix, valid coordinates
    lla[10, 0] = 91.0
    lla[20] = pymap3d.enu2geodetic(300e3, 0.0, 0.0, *ORIGIN)
    lla[30] = (0.0, 0.0, 0.0)
    bag = tmp_path / "gnss.bag"
    write_fixes(bag, lla)
    ref, epochs = gnss_reference([bag], GnssReferenceConfig())
    assert ref.excluded == {IMPOSSIBLE: 2, UNREACHABLE: 2}
    assert epochs.counts["rtk_fixed"] == 50 and epochs.counts[UNREACHABLE] == 2
    assert epochs.origin == pytest.approx(tuple(lla[1]))
    good = np.ones(50, dtype=bool)
    good[[0, 10, 20, 30]] = False
    np.testing.assert_allclose(ref.positions, enu[good] - enu[1], atol=1e-3)
    assert np.flatnonzero(epochs.quality == QUALITIES.index("no_fix")).tolist() == [0, 10, 20, 30]


def test_no_fix_passing_the_gate_is_one_error_naming_bag_and_topic(tmp_path: Path) -> None:
    _, lla = line_east(5)
    lla[:, :2] = 0.0  # null island: what a receiver sends before it has a position
    bag = tmp_path / "gnss.bag"
    write_fixes(bag, lla)
    with pytest.raises(SlamError, match=r"gnss\.bag: .*'/fix' passes.*impossible coordinates 5"):
        gnss_reference([bag], GnssReferenceConfig())


def test_a_given_origin_must_be_on_earth(tmp_path: Path) -> None:
    args = ["evaluate", "est.txt", "--reference", "gnss.bag", "--origin", "91,11.6,480"]
    result = CliRunner().invoke(app, [*args, "--out", str(tmp_path)])
    assert result.exit_code == 2 and "--origin 91,11.6,480: not a latitude" in result.output
