from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pymap3d
import pytest
from scipy.spatial.transform import Rotation
from typer.testing import CliRunner

from evaluation.reference import GnssReferenceConfig, gnss_reference
from slam.cli import app
from slam.geometry.trajectory import Trajectory
from slam.io.trajectory_files import read_trajectory, write_tum
from tests.bagmaker import RawBag, fix_msg

runner = CliRunner()
ORIGIN = (48.30, 11.60, 480.0)


def gnss_bag(path: Path) -> dict:
    """A line east at 1 m/s; fixes at 5 Hz of every kind, with known ENU truth."""
    truth = {"enu": [], "kind": []}
    with RawBag(path, "ros1") as bag:
        for k in range(100):
            t = 100.0 + 0.2 * k
            enu = (0.2 * k, 0.5, 0.1)
            lat, lon, alt = pymap3d.enu2geodetic(*enu, *ORIGIN)
            kind = [
                "fixed",
                "fixed",
                "float",
                "single",
                "nofix",
                "nan",
                "fixed",
                "fixed",
                "fixed",
                "fixed",
            ][k % 10]
            status, var = {
                "fixed": (2, 1e-4),
                "float": (2, 0.04),
                "single": (0, 1.0),
                "nofix": (-1, 0.0),
                "nan": (2, 1e-4),
            }[kind]
            if kind in ("nofix", "nan"):
                lat = lon = alt = np.nan
            bag.write(
                "/fix",
                "sensor_msgs/msg/NavSatFix",
                fix_msg(bag.ts, t, lat, lon, alt, status, var),
                t + 0.05,
            )
            truth["enu"].append(enu)
            truth["kind"].append(kind)
    return truth


def test_gnss_reference_matches_pymap3d_and_counts_exclusions(tmp_path: Path) -> None:
    bag = tmp_path / "gnss.bag"
    truth = gnss_bag(bag)
    ref, epochs = gnss_reference([bag], GnssReferenceConfig(origin=ORIGIN))
    fixed = [k == "fixed" for k in truth["kind"]]
    np.testing.assert_allclose(ref.positions, np.array(truth["enu"])[fixed], atol=1e-3)
    assert ref.excluded == {"rtk_float": 10, "single": 10, "no_fix": 20}
    assert epochs.counts["rtk_fixed"] == 60 and len(epochs.stamps) == 100
    # default origin: the first accepted fix
    ref2, _ = gnss_reference([bag], GnssReferenceConfig())
    np.testing.assert_allclose(ref2.positions[0], [0, 0, 0], atol=1e-6)
    wider, _ = gnss_reference(
        [bag], GnssReferenceConfig(origin=ORIGIN, qualities=("rtk_fixed", "rtk_float"))
    )
    assert len(wider) == 70


def test_evaluate_cli_against_a_gnss_bag(tmp_path: Path) -> None:
    bag = tmp_path / "gnss.bag"
    gnss_bag(bag)
    t = 100.0 + np.arange(0, 20.0, 0.1)
    lever = np.array([-0.25, 0.0, 0.35])
    # a LiDAR trajectory whose antenna follows the truth, drifting 1 cm/s across after 10 s
    antenna = np.c_[t - 100.0, 0.5 + 0.01 * np.clip(t - 110.0, 0, None), np.full_like(t, 0.1)]
    est = Trajectory(t, antenna - lever, Rotation.identity(len(t)), name="est")
    write_tum(est, tmp_path / "est.txt")
    out = tmp_path / "eval"
    result = runner.invoke(
        app,
        [
            "evaluate",
            str(tmp_path / "est.txt"),
            "--reference",
            str(bag),
            "--origin",
            ",".join(map(str, ORIGIN)),
            "--align",
            "none",
            "--lever-arm",
            "-0.25,0,0.35",
            "--out",
            str(out),
        ],
    )
    assert result.exit_code == 0, result.output
    m = json.loads((out / "metrics.json").read_text())
    assert set(m) >= {"global_error", "per_second", "ape", "rpe", "time_offset", "segments"}
    assert m["global_error"]["final"] == pytest.approx(0.01 * (119.8 - 110.0), abs=2e-3)
    assert m["per_second"]["cross"] == pytest.approx(
        0.01 * np.sqrt(45 / 95), abs=2e-3
    )  # drift in 45 of 95 windows
    assert m["reference_excluded"] == {"rtk_float": 10, "single": 10, "no_fix": 20}
    assert m["rpe"] is None  # a GNSS reference has no orientation
    report = (out / "report.md").read_text()
    assert "| est |" in report and "no_fix 20" in report
    assert {p.name for p in out.glob("*.png")} == {
        "global_error.png",
        "per_second_error.png",
        "trajectories.png",
        "error_since_gnss_loss.png",
    }


def test_evaluate_several_estimates_and_bad_input(tmp_path: Path) -> None:
    t = np.arange(0, 30.0, 0.1)
    ref = Trajectory(t, np.c_[t, np.sin(t / 5), 0 * t], Rotation.identity(len(t)), name="gt")
    write_tum(ref, tmp_path / "gt.txt")
    for name, shift in (("a", 0.1), ("b", 0.3)):
        write_tum(
            ref.transformed(Rotation.identity(), np.array([shift, 0, 0])), tmp_path / f"{name}.txt"
        )
    out = tmp_path / "cmp"
    result = runner.invoke(
        app,
        [
            "evaluate",
            str(tmp_path / "a.txt"),
            str(tmp_path / "b.txt"),
            "-r",
            str(tmp_path / "gt.txt"),
            "--align",
            "none",
            "--no-plots",
            "-o",
            str(out),
        ],
    )
    assert result.exit_code == 0, result.output
    both = json.loads((out / "metrics.json").read_text())["estimates"]
    assert [round(e["global_error"]["mean"], 6) for e in both] == [0.1, 0.3]
    assert read_trajectory(tmp_path / "a.txt").positions[0, 0] == pytest.approx(0.1)
    bad = runner.invoke(
        app,
        [
            "evaluate",
            str(tmp_path / "a.txt"),
            "-r",
            str(tmp_path / "gt.txt"),
            "--align",
            "sim3",
            "-o",
            str(out),
        ],
    )
    assert bad.exit_code == 2 and "--align sim3" in bad.output
    missing = runner.invoke(
        app,
        ["evaluate", str(tmp_path / "nope.txt"), "-r", str(tmp_path / "gt.txt"), "-o", str(out)],
    )
    assert missing.exit_code == 2 and "nope.txt: no such file" in missing.output
    (tmp_path / "junk.txt").write_text("1 2 3\n")
    junk = runner.invoke(
        app,
        ["evaluate", str(tmp_path / "junk.txt"), "-r", str(tmp_path / "gt.txt"), "-o", str(out)],
    )
    assert junk.exit_code == 2 and "3 columns" in junk.output
