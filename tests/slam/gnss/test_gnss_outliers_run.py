"""Garbage GNSS through `slam run` and `slam evaluate`: a bad first fix and fixes hundreds of
kilometres off neither place nor rotate the map, and are counted by reason in run.json and in
the evaluation against the bag's own GNSS."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pymap3d
import pytest
from rosbags.rosbag1 import Reader
from typer.testing import CliRunner

from slam.cli import app
from slam.gnss.gate import IMPOSSIBLE, UNREACHABLE
from slam.io.trajectory_files import read_trajectory
from slam.outputs.gnss_used import read_gnss_used
from slam.sim.config import SimConfig
from slam.sim.simulation import simulate
from tests.bagmaker import RawBag
from tests.slam.conftest import run_slam


@pytest.fixture(scope="module")
def open_sky(tmp_path_factory: pytest.TempPathFactory) -> Path:
    """A 3 s row drive under open sky (RTK fixed throughout), 32 beams: 30 scans, 30 fixes."""
    config = SimConfig.model_validate(
        {
            "drive": {"seconds": 3.0, "standstill": 0.5},
            "lidar": {"columns": 512, "beams": 32},
            "gnss": {"model": "open"},
            "seed": 1,
        }
    )
    return simulate(config, tmp_path_factory.mktemp("open_sky")).bag


def with_fixes_replaced(bag: Path, out: Path, lla: dict[int, tuple[float, float, float]]) -> Path:
    """A copy of the bag, without the simulator's meta.json beside it (the origin is then found
    from the fixes), with fix k at lla[k]."""
    out.mkdir()
    copy = out / "run.bag"
    with Reader(bag) as reader, RawBag(copy, "ros1") as writer:
        k = 0
        for conn, stamp, raw in reader.messages():
            if conn.topic not in writer.conns:
                writer.conns[conn.topic] = writer.writer.add_connection(
                    conn.topic, conn.msgtype, typestore=writer.ts
                )
            if conn.msgtype == "sensor_msgs/msg/NavSatFix":
                if k in lla:
                    msg = writer.ts.deserialize_ros1(raw, conn.msgtype)
                    msg.latitude, msg.longitude, msg.altitude = map(float, lla[k])
                    raw = writer.ts.serialize_ros1(msg, conn.msgtype)
                k += 1
            writer.writer.write(writer.conns[conn.topic], stamp, raw)
    return copy


def simulator_meta(bag: Path) -> dict:
    return json.loads((bag.parent / "meta.json").read_text())


def test_garbage_fixes_are_counted_and_the_map_stays_in_place(
    open_sky: Path, tmp_path: Path
) -> None:
    meta = simulator_meta(open_sky)
    origin = tuple(meta["origin"][k] for k in ("lat", "lon", "alt"))
    garbage = {
        0: pymap3d.enu2geodetic(2e3, 1.5e3, 0.0, *origin),  # the first fix: 2.5 km off
        12: (91.0, origin[1], origin[2]),
        20: pymap3d.enu2geodetic(300e3, 0.0, 0.0, *origin),
        21: (0.0, 0.0, 0.0),
    }
    bag = with_fixes_replaced(open_sky, tmp_path / "bag", garbage)
    config = tmp_path / "gnss.yaml"
    config.write_text(
        f"gnss: {{lever_arm: {meta['lever_arm']}, advanced: {{heading_distance: 2.0}}}}\n"
    )
    out = tmp_path / "run"
    report = run_slam([str(bag), "--out", str(out), "--config", str(config)])
    gnss = report["gnss"]
    assert gnss["by_reason"][IMPOSSIBLE] == 2 and gnss["by_reason"][UNREACHABLE] == 2
    assert report["frame"] == "enu" and gnss["used"] >= gnss["fixes"] - 5
    # the ENU origin is the antenna where the drive starts (the simulator's frame is ENU at
    # meta.json's origin), not the bad first fix
    truth = read_trajectory(open_sky.parent / "reference_tum.txt")
    antenna = truth.positions[0] + truth.orientations[0].apply(meta["lever_arm"])
    lat, lon, alt = (report["origin"][k] for k in range(3))
    assert np.linalg.norm(pymap3d.geodetic2enu(lat, lon, alt, *origin) - antenna) < 0.5
    assert json.loads((out / "map.json").read_text())["origin"]["latitude"] == lat
    used = read_gnss_used(out / gnss["used_file"])  # what the evaluation's outages are made of
    assert len(used) == gnss["used"] and np.all(np.diff(used) > 0)
    lever = ",".join(map(str, meta["lever_arm"]))
    result = CliRunner().invoke(
        app,
        ["evaluate", str(out), "--out", str(tmp_path / "eval"), "--align", "none"]
        + ["--lever-arm", lever, "--no-plots"],
    )
    assert result.exit_code == 0, result.output
    assert "reference: GNSS of" in result.output  # the bag's own GNSS
    metrics = json.loads((tmp_path / "eval" / "metrics.json").read_text())
    assert metrics["reference_excluded"] == {IMPOSSIBLE: 2, UNREACHABLE: 2}
    assert metrics["global_error"]["max"] < 0.1  # in ENU, unaligned: centimetres, not km


def test_no_fix_left_is_one_warning_and_the_reference_one_error(
    open_sky: Path, tmp_path: Path
) -> None:
    """Every fix at null island: the run maps in the odometry frame and says why; an evaluation
    against the bag's GNSS has nothing to compare with."""
    bag = with_fixes_replaced(open_sky, tmp_path / "bag", dict.fromkeys(range(100), (0, 0, 0)))
    config = tmp_path / "short.yaml"
    config.write_text("input: {max_scans: 8}\n")
    out = tmp_path / "run"
    result = CliRunner().invoke(app, ["run", str(bag), "--out", str(out), "--config", str(config)])
    assert result.exit_code == 0, result.output
    warning = [line for line in result.output.splitlines() if line.startswith("warning:")]
    assert len(warning) == 1 and f"{IMPOSSIBLE} " in warning[0]
    assert "not georeferenced" in warning[0]
    report = json.loads((out / "run.json").read_text())
    assert [f"warning: {line}" for line in report["warnings"]] == warning
    assert report["frame"] == "odom" and report["gnss"]["used"] == 0
    assert report["gnss"]["by_reason"][IMPOSSIBLE] == report["gnss"]["fixes"] > 0
    result = CliRunner().invoke(app, ["evaluate", str(out), "--out", str(tmp_path / "eval")])
    assert result.exit_code == 2, result.output
    (line,) = [line for line in result.output.splitlines() if line.startswith("error:")]
    assert str(bag) in line and "'/fix'" in line and IMPOSSIBLE in line
