"""Our APE/RPE equal evo's own tools on evo's KITTI 00 data, to 1e-9, and a computation by hand
in numpy (our metrics call evo's functions: evo against evo alone would not catch a wrong call)."""

from __future__ import annotations

import json
import subprocess
import sys
import zipfile
from pathlib import Path

import numpy as np
import pytest

from evaluation.association import associate
from evaluation.evaluate import EvaluationOptions, evaluate
from evaluation.evo_metrics import rpe
from slam.io.trajectory_files import read_trajectory

EVO_BIN = Path(sys.executable).parent


def evo_cli(tool: str, args: list[str], tmp: Path) -> dict[str, float]:
    out = tmp / f"{tool}_{len(list(tmp.iterdir()))}.zip"
    subprocess.run(
        [str(EVO_BIN / tool), *args, "--save_results", str(out), "--no_warnings"],
        check=True,
        capture_output=True,
        cwd=tmp,
    )
    with zipfile.ZipFile(out) as z:
        return json.loads(z.read("stats.json"))


def saved(shared: Path, name: str) -> dict[str, float]:
    with zipfile.ZipFile(shared / "evo" / "res_files" / name) as z:
        return json.loads(z.read("stats.json"))


def close(ours: dict, theirs: dict, tol: float = 1e-9) -> None:
    for key in ("rmse", "mean", "median", "std", "min", "max", "sse"):
        assert ours[key] == pytest.approx(theirs[key], abs=tol, rel=0), key


@pytest.fixture
def kitti(shared_data: Path):
    evo = shared_data / "evo"
    return evo / "KITTI_00_gt.txt", evo / "KITTI_00_ORB.txt"


def test_ape_equals_evo_ape(kitti, shared_data: Path, tmp_path: Path) -> None:
    gt, orb = kitti
    ref, est = read_trajectory(gt), read_trajectory(orb)
    plain = evaluate(est, ref, EvaluationOptions(align="none")).ape
    aligned = evaluate(est, ref, EvaluationOptions(align="se3")).ape
    close(plain, evo_cli("evo_ape", ["kitti", str(gt), str(orb)], tmp_path))
    close(aligned, evo_cli("evo_ape", ["kitti", str(gt), str(orb), "-a"], tmp_path))
    close(aligned, saved(shared_data, "orb_ape.zip"))  # evo's own saved result


def write_kitti(traj, path: Path) -> Path:
    m = np.concatenate([traj.orientations.as_matrix(), traj.positions[:, :, None]], axis=2)
    np.savetxt(path, m.reshape(-1, 12), fmt="%.17g")
    return path


def test_rpe_equals_evo_rpe(kitti, shared_data: Path, tmp_path: Path) -> None:
    gt, orb = kitti
    m = associate(read_trajectory(orb), read_trajectory(gt))
    # RPE uses orientations, which we hold exactly orthonormal (KITTI's matrices are so to ~1e-8):
    # evo gets the very poses we use, and then agrees to 1e-9.
    ref_file, est_file = (
        write_kitti(m.ref, tmp_path / "gt.txt"),
        write_kitti(m.est, tmp_path / "est.txt"),
    )
    for delta, unit, flag in ((10, "frames", "f"), (1, "frames", "f"), (10, "m", "m")):
        ours = rpe(m.est, m.ref, delta=delta, unit=unit)
        close(
            ours,
            evo_cli(
                "evo_rpe",
                [
                    "kitti",
                    str(ref_file),
                    str(est_file),
                    "--delta",
                    str(delta),
                    "--delta_unit",
                    flag,
                ],
                tmp_path,
            ),
        )
    # (evo's saved orb_rpe.zip of 2018 is not compared: evo has since changed how it picks the
    # pairs of a metric delta; the saved APE above still matches.)


def by_hand_statistics(errors: np.ndarray) -> dict[str, float]:
    return {
        "rmse": float(np.sqrt(np.mean(errors**2))),
        "mean": float(errors.mean()),
        "median": float(np.median(errors)),
        "std": float(errors.std()),
        "min": float(errors.min()),
        "max": float(errors.max()),
        "sse": float(np.sum(errors**2)),
    }


def test_ape_and_rpe_equal_a_computation_by_hand(kitti) -> None:
    """Independent of evo (which our metrics call): Umeyama's SE(3) fit and the position
    errors in numpy, and the relative translation errors over 10 frames."""
    gt, orb = kitti
    est, ref = read_trajectory(orb), read_trajectory(gt)
    m = associate(est, ref)
    p, q = m.est.positions, m.ref.positions
    centred_p, centred_q = p - p.mean(axis=0), q - q.mean(axis=0)
    u, _, vt = np.linalg.svd(centred_q.T @ centred_p)
    flip = np.diag([1.0, 1.0, np.sign(np.linalg.det(u @ vt))])
    rotation = u @ flip @ vt
    translation = q.mean(axis=0) - rotation @ p.mean(axis=0)
    aligned = evaluate(est, ref, EvaluationOptions(align="se3")).ape
    close(
        aligned, by_hand_statistics(np.linalg.norm(p @ rotation.T + translation - q, axis=1)), 1e-6
    )
    plain = evaluate(est, ref, EvaluationOptions(align="none")).ape
    close(plain, by_hand_statistics(np.linalg.norm(p - q, axis=1)), 1e-9)

    def poses(traj) -> np.ndarray:
        out = np.tile(np.eye(4), (len(traj.positions), 1, 1))
        out[:, :3, :3] = traj.orientations.as_matrix()
        out[:, :3, 3] = traj.positions
        return out

    e, r = poses(m.est), poses(m.ref)
    steps = [
        np.linalg.inv(np.linalg.inv(r[i]) @ r[i + 10]) @ (np.linalg.inv(e[i]) @ e[i + 10])
        for i in range(0, len(e) - 10, 10)  # consecutive, not overlapping, pairs (evo's)
    ]
    by_hand = by_hand_statistics(np.array([np.linalg.norm(s[:3, 3]) for s in steps]))
    close(rpe(m.est, m.ref, delta=10, unit="frames"), by_hand, 1e-9)
