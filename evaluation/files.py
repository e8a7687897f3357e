"""Trajectory files: TUM (t x y z qx qy qz qw) and KITTI (3×4 row-major poses, times optional)."""

from __future__ import annotations

from pathlib import Path

import numpy as np
from scipy.spatial.transform import Rotation

from evaluation.trajectory import QUALITIES, Trajectory
from slam.errors import SlamError
from slam.io.atomic import atomic_path


def read_trajectory(path: Path, times: Path | None = None) -> Trajectory:
    """A TUM or KITTI file, told apart by its column count (8 or 12).

    KITTI poses take their stamps from `times` (one per line, as KITTI's times.txt), else from a
    `times.txt` beside the file, else their index (pose i at i seconds): index matching.
    """
    path = Path(path)
    try:
        data = np.loadtxt(path, comments="#", ndmin=2)
    except (OSError, ValueError) as exc:
        raise SlamError(f"{path}: not a readable TUM or KITTI trajectory ({exc})") from exc
    if data.size == 0:
        raise SlamError(f"{path}: no poses")
    truth = np.full(len(data), QUALITIES.index("truth"))
    if data.shape[1] == 8:
        return Trajectory(
            data[:, 0], data[:, 1:4], Rotation.from_quat(data[:, 4:8]), truth, path.stem
        )
    if data.shape[1] == 12:
        m = data.reshape(-1, 3, 4)
        stamps = _kitti_times(path, times, len(data))
        return Trajectory(stamps, m[:, :, 3], Rotation.from_matrix(m[:, :, :3]), truth, path.stem)
    raise SlamError(f"{path}: {data.shape[1]} columns; TUM files have 8, KITTI files 12")


def _kitti_times(path: Path, times: Path | None, n: int) -> np.ndarray:
    candidate = times or (path.parent / "times.txt")
    if times is not None or candidate.exists():
        stamps = np.loadtxt(candidate, ndmin=1)
        if len(stamps) != n:
            raise SlamError(f"{candidate}: {len(stamps)} times for {n} poses in {path}")
        return stamps
    return np.arange(n, dtype=np.float64)


def write_tum(traj: Trajectory, path: Path) -> None:
    quat = (
        traj.orientations.as_quat()
        if traj.orientations is not None
        else np.tile([0, 0, 0, 1.0], (len(traj), 1))
    )
    with atomic_path(Path(path)) as tmp:
        np.savetxt(
            tmp,
            np.c_[traj.stamps, traj.positions, quat],
            fmt=["%.9f"] + ["%.6f"] * 3 + ["%.9f"] * 4,
        )
