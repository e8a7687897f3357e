"""The simulator's outputs, read back through the same reader users use."""

from __future__ import annotations

import csv
import json
from pathlib import Path

import numpy as np
import pymap3d
import pytest
from scipy.spatial.transform import Rotation, Slerp

from slam.io import GnssFix, ImuSample, Scan, open_source
from slam.io.records import STATUS_GBAS_FIX
from slam.sim.config import SimConfig
from slam.sim.gnss import NONE_Q, sky_obstruction, target_quality
from slam.sim.scene import CLASS_NAMES, GROUND, PANEL, POLE, VEGETATION, Scene
from slam.sim.simulation import simulate
from slam.sim.trajectory import GRAVITY
from tests.slam.sim.conftest import small_config


class Reference:
    """reference_tum.txt as an interpolating pose function."""

    def __init__(self, path: Path) -> None:
        data = np.loadtxt(path)
        self.t = data[:, 0]
        self.p = data[:, 1:4]
        self.slerp = Slerp(self.t, Rotation.from_quat(data[:, 4:8]))

    def position(self, t: np.ndarray) -> np.ndarray:
        return np.stack([np.interp(t, self.t, self.p[:, i]) for i in range(3)], axis=-1)

    def rotation(self, t: np.ndarray) -> Rotation:
        return self.slerp(t)


def read_all(out: Path) -> tuple[list[Scan], list[ImuSample], list[GnssFix]]:
    with open_source([out / json.loads((out / "meta.json").read_text())["bag"]]) as source:
        records = list(source.records())
    return (
        [r for r in records if isinstance(r, Scan)],
        [r for r in records if isinstance(r, ImuSample)],
        [r for r in records if isinstance(r, GnssFix)],
    )


def test_outputs_exist_and_agree(row_sim) -> None:
    config, result = row_sim
    out = result.out_dir
    meta = json.loads((out / "meta.json").read_text())
    scans, imu, fixes = read_all(out)
    assert (
        (len(scans), len(imu), len(fixes))
        == (120, 2400, 120)
        == (meta["counts"]["scans"], meta["counts"]["imu"], meta["counts"]["gnss"])
    )
    labels = np.load(out / "labels.npz")
    assert labels["labels"].shape == (120, 64 * 512)
    assert tuple(labels["class_names"]) == CLASS_NAMES
    np.testing.assert_allclose(labels["stamps"], [s.stamp for s in scans], atol=1e-6)
    ref = np.loadtxt(out / "reference_tum.txt")
    assert np.all(np.diff(ref[:, 0]) > 0) and np.median(np.diff(ref[:, 0])) == pytest.approx(
        1 / 200, abs=1e-6
    )
    assert ref[0, 0] <= scans[0].stamp and ref[-1, 0] >= scans[-1].stamp + 0.099  # same clock
    travelled = np.linalg.norm(np.diff(ref[:, 1:4], axis=0), axis=1).sum()
    assert meta["path_length_m"] == pytest.approx(travelled, rel=0.01) and travelled > 3.0
    for s in scans[:3]:
        assert s.time is not None and 0 <= s.time.min() and s.time.max() < 0.1
        assert s.ring.max() == 63
    assert meta["topics"] == {"points": "/ouster/points", "imu": "/ouster/imu", "gnss": "/fix"}
    assert meta["lever_arm"] == list(config.gnss.lever_arm)
    assert meta["config"]["seed"] == 4


def test_imu_integrates_onto_the_reference(row_sim) -> None:
    """One second of the simulated IMU, integrated from the true state, lands within a few cm."""
    config, result = row_sim
    out = result.out_dir
    _, imu, _ = read_all(out)
    ref = Reference(out / "reference_tum.txt")
    offset = np.array(json.loads((out / "meta.json").read_text())["imu_offset"])
    stamps = np.array([s.stamp for s in imu])
    for t0 in (stamps[0] + 7.0, stamps[0] + 10.0):  # while moving, with steering wobble
        k0 = int(np.searchsorted(stamps, t0))
        t0 = stamps[k0]

        def imu_point(t):
            return ref.position(t) + ref.rotation(t).apply(offset)

        h = 1e-3
        R = ref.rotation(t0)
        p = imu_point(t0)
        v = (imu_point(t0 + h) - imu_point(t0 - h)) / (2 * h)
        for k in range(k0, k0 + 200):
            dt = stamps[k + 1] - stamps[k]
            a = R.apply(imu[k].linear_acceleration) + GRAVITY
            p = p + v * dt + 0.5 * a * dt**2
            v = v + a * dt
            R = R * Rotation.from_rotvec(imu[k].angular_velocity * dt)
        t1 = stamps[k0 + 200]
        assert np.linalg.norm(p - imu_point(t1)) < 0.05
        assert (R.inv() * ref.rotation(t1)).magnitude() < np.deg2rad(0.5)


def test_scans_reprojected_with_the_reference_land_on_the_scene(row_sim) -> None:
    config, result = row_sim
    out = result.out_dir
    scans, _, _ = read_all(out)
    labels = np.load(out / "labels.npz")["labels"]
    ref = Reference(out / "reference_tum.txt")
    scene = Scene(SimConfig.model_validate(json.loads((out / "meta.json").read_text())["config"]))
    checked = {GROUND: 0, PANEL: 0, POLE: 0}
    for k in (30, 95, 119):
        scan = scans[k]
        cls = labels[k][scan.source_index]
        t = scan.absolute_times()
        world = ref.position(t) + ref.rotation(t).apply(scan.points)
        g = cls == GROUND
        if g.any():
            residual = world[g, 2] - scene.height(world[g, :2])
            assert np.median(np.abs(residual)) < 0.03 and np.percentile(np.abs(residual), 95) < 0.08
            checked[GROUND] += g.sum()
        pnl = cls == PANEL
        for row in scene.rows:
            sel = pnl & (world[:, 1] >= row.y_low - 0.1) & (world[:, 1] <= row.y_high + 0.1)
            if sel.sum() < 10:
                continue
            table = np.clip(
                np.searchsorted(row.table_x0, world[sel, 0]) - 1, 0, len(row.table_x0) - 1
            )
            on_plane = scene.panel_z(row, table, world[sel, 0], world[sel, 1])
            dist = (world[sel, 2] - on_plane) * scene.panel_normals(row, table)[:, 2]
            assert np.median(np.abs(dist)) < 0.03
            checked[PANEL] += sel.sum()
        pole = cls == POLE
        if pole.any():
            best = np.full(pole.sum(), np.inf)
            for row in scene.rows:
                for yl in row.pole_lines:
                    dx = world[pole, 0][:, None] - row.pole_x[None, :]
                    d = np.sqrt(dx**2 + (world[pole, 1] - yl)[:, None] ** 2).min(axis=1)
                    best = np.minimum(best, d)
            assert np.median(np.abs(best - config.park.pole_radius)) < 0.03
            checked[POLE] += pole.sum()
    assert all(v > 20 for v in checked.values()), checked


def test_high_vegetation_hides_what_is_behind(tmp_path: Path) -> None:
    stats = {}
    for level in ("none", "high"):
        cfg = small_config(vegetation={"level": level}, drive={"seconds": 1.0})
        stats[level] = simulate(cfg, tmp_path / level).stats.as_dict()
    high, none = stats["high"], stats["none"]
    veg = CLASS_NAMES[VEGETATION]
    assert high["fraction_by_range"][veg][0] > 0.8  # most returns near the sensor are vegetation
    assert none["fraction"][veg] == 0.0
    # little is seen behind: the ground almost vanishes, far returns (panels above the grass) thin out
    ground = CLASS_NAMES[GROUND]
    assert (
        high["fraction"][ground] * high["returns"]
        < 0.05 * none["fraction"][ground] * none["returns"]
    )
    assert sum(high["returns_by_range"][2:]) < 0.7 * sum(none["returns_by_range"][2:])


def test_gnss_is_rtk_in_the_open_and_degrades_in_the_corridor(row_sim) -> None:
    config, result = row_sim
    out = result.out_dir
    _, _, fixes = read_all(out)
    with open(out / "gnss_truth.csv") as f:
        truth = list(csv.DictReader(f))
    assert len(truth) == len(fixes)
    lat0, lon0, alt0 = config.gnss.origin
    ref = Reference(out / "reference_tum.txt")
    lever = np.array(config.gnss.lever_arm)
    for fix, row in zip(fixes, truth, strict=True):
        enu = np.array([float(row["east"]), float(row["north"]), float(row["up"])])
        t = np.array([fix.stamp])
        np.testing.assert_allclose(
            enu, (ref.position(t) + ref.rotation(t).apply(lever))[0], atol=2e-3
        )
        lla = pymap3d.enu2geodetic(*enu, lat0, lon0, alt0)
        assert float(row["lat"]) == pytest.approx(lla[0], abs=1e-9)
        if row["quality"] == "fixed":
            assert fix.status == STATUS_GBAS_FIX and fix.horizontal_std < 0.03
            measured = pymap3d.geodetic2enu(
                fix.latitude, fix.longitude, fix.altitude, lat0, lon0, alt0
            )
            assert np.linalg.norm(np.array(measured[:2]) - enu[:2]) < 0.08
    qualities = [r["quality"] for r in truth]
    assert qualities[0] == "fixed"  # standing in the open at the row end
    assert "float" in qualities[-20:]  # inside the corridor, beside the panels


def test_no_fix_under_a_panel() -> None:
    scene = Scene(SimConfig())
    row = scene.rows[2]
    under = np.array([20.0, row.y, 1.2])
    assert sky_obstruction(scene, under) == 90.0 and target_quality(90.0) == NONE_Q
    open_sky = np.array([-15.0, row.y, 1.4])
    assert sky_obstruction(scene, open_sky) == 0.0


@pytest.mark.parametrize("fmt", ["ros2-sqlite3", "ros2-mcap"])
def test_ros2_formats(tmp_path: Path, fmt: str) -> None:
    result = simulate(
        small_config(format=fmt, drive={"seconds": 0.5}, vegetation={"level": "low"}), tmp_path
    )
    assert result.bag.is_dir()
    with open_source([result.bag]) as source:
        assert source.format == fmt
        assert {t.name: t.count for t in source.topics()} == {
            "/fix": 5,
            "/ouster/imu": 100,
            "/ouster/points": 5,
        }


def test_deterministic_and_independent_of_workers(tmp_path: Path) -> None:
    cfg = small_config(drive={"seconds": 0.6})
    a = simulate(cfg, tmp_path / "a", workers=1)
    b = simulate(cfg, tmp_path / "b", workers=2)
    la, lb = (
        np.load(a.out_dir / "labels.npz")["labels"],
        np.load(b.out_dir / "labels.npz")["labels"],
    )
    np.testing.assert_array_equal(la, lb)
    sa, _, fa = read_all(a.out_dir)
    sb, _, fb = read_all(b.out_dir)
    for x, y in zip(sa, sb, strict=True):
        np.testing.assert_array_equal(x.points, y.points)
    assert [f.latitude for f in fa] == [f.latitude for f in fb]
    c = simulate(small_config(drive={"seconds": 0.6}, seed=5), tmp_path / "c")
    assert not np.array_equal(np.load(c.out_dir / "labels.npz")["labels"], la)


def test_truth_against_the_simulated_rtk_fixes(row_sim, tmp_path: Path) -> None:
    """The evaluation reads the simulator's GNSS: the true trajectory is within RTK noise of it,
    the lever arm coming from meta.json."""
    from typer.testing import CliRunner

    from slam.cli import app

    _, result = row_sim
    out = tmp_path / "eval"
    run = CliRunner().invoke(
        app,
        [
            "evaluate",
            str(result.out_dir / "reference_tum.txt"),
            "--reference",
            str(result.bag),
            "--align",
            "none",
            "--no-plots",
            "--out",
            str(out),
        ],
    )
    assert run.exit_code == 0, run.output
    assert "lever arm (-0.25, 0.0, 0.35)" in run.output
    metrics = json.loads((out / "metrics.json").read_text())
    assert metrics["global_error"]["mean"] < 0.04
    assert (
        metrics["reference_excluded"].get("rtk_float", 0) > 0
    )  # the corridor's float fixes are left out
