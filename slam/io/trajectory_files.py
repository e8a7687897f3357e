"""Trajectory files: TUM (t x y z qx qy qz qw) and KITTI (3×4 row-major poses, times optional)."""

from __future__ import annotations

from pathlib import Path

import numpy as np
from scipy.spatial.transform import Rotation

from slam.errors import SlamError
from slam.geometry.trajectory import QUALITIES, Trajectory
from slam.io.atomic import atomic_path

NON_FINITE = "non_finite_rows"  # the key of `Trajectory.excluded` counting rows with NaN or inf
REPEATED = "repeated_stamp_rows"  # ... and rows whose stamp an earlier row already has
SKIPPED_ROWS = {
    NON_FINITE: "rows with NaN or inf",
    REPEATED: "rows repeating an earlier row's stamp",
}


def read_trajectory(path: Path, times: Path | None = None) -> Trajectory:
    """A TUM or KITTI file, told apart by its column count (8 or 12).

    KITTI poses take their stamps from `times` (one per line, as KITTI's times.txt), else from a
    `times.txt` beside the file, else their index (pose i at i seconds): index matching.

    A row with a NaN or inf is skipped and counted in `excluded[NON_FINITE]`: loggers write NaN
    for an epoch without a pose, and the other epochs still hold. So is a row repeating an
    earlier row's stamp (`excluded[REPEATED]`): two poses at one instant, of which one is wrong. A zero quaternion is an error
    naming its line instead: it is no missing epoch but a writer that filled in no orientation,
    which then holds for every row it wrote.
    """
    path = Path(path)
    data, lines = _numbered_rows(path)
    finite = np.isfinite(data).all(axis=1)
    if not finite.any():
        raise SlamError(f"{path}: no row without NaN or inf ({len(data)} rows)")
    if data.shape[1] == 8:
        rows = data[finite]
        zero = np.flatnonzero(np.linalg.norm(rows[:, 4:8], axis=1) == 0)
        if zero.size:
            raise SlamError(
                f"{path}: line {lines[finite][zero[0]]}: zero quaternion (qx qy qz qw all 0, "
                f"in {zero.size} of {len(rows)} rows)"
            )
        stamps, positions, rotations = rows[:, 0], rows[:, 1:4], Rotation.from_quat(rows[:, 4:8])
    elif data.shape[1] == 12:
        m = data[finite].reshape(-1, 3, 4)
        stamps = _kitti_times(path, times, len(data))[finite]
        positions, rotations = m[:, :, 3], Rotation.from_matrix(m[:, :, :3])
    else:
        raise SlamError(f"{path}: {data.shape[1]} columns; TUM files have 8, KITTI files 12")
    # Rows are sorted by stamp; of rows sharing one, the first in the file is kept.
    order = np.argsort(stamps, kind="stable")
    first = order[np.r_[True, np.diff(stamps[order]) > 0]]
    truth = np.full(len(first), QUALITIES.index("truth"))
    skipped = {NON_FINITE: int((~finite).sum()), REPEATED: len(stamps) - len(first)}
    excluded = {reason: n for reason, n in skipped.items() if n}
    return Trajectory(stamps[first], positions[first], rotations[first], truth, path.stem, excluded)


def _numbered_rows(path: Path) -> tuple[np.ndarray, np.ndarray]:
    """The numbers of a text file, one row per line, and each row's line number (from 1): errors
    can then name the line, comments and blank lines included in the count."""
    try:
        text = path.read_text()
    except (OSError, UnicodeDecodeError) as exc:
        raise SlamError(f"{path}: not a readable TUM or KITTI trajectory ({exc})") from exc
    numbered = [
        (number, line)
        for number, line in enumerate(text.splitlines(), 1)
        if line.strip() and not line.lstrip().startswith("#")
    ]
    if not numbered:
        raise SlamError(f"{path}: no poses")
    try:
        data = np.loadtxt([line for _, line in numbered], comments="#", ndmin=2)
    except ValueError as exc:
        raise SlamError(f"{path}: {_first_bad_line(numbered)}") from exc
    return data, np.array([number for number, _ in numbered])


def _first_bad_line(numbered: list[tuple[int, str]]) -> str:
    """Which line numpy could not read, by the file's own line number (numpy counts rows)."""
    first, width = numbered[0][0], len(numbered[0][1].split())
    for number, line in numbered:
        fields = line.split()
        if len(fields) != width:
            return f"line {number} has {len(fields)} columns, line {first} {width}"
        try:
            [float(v) for v in fields]
        except ValueError:
            return f"line {number} holds a value that is not a number"
    return "not a readable TUM or KITTI trajectory"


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
