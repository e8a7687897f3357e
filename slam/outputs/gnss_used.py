"""`gnss_used.csv`: the fixes the graph used, each its stamp and ENU antenna position, so that an
evaluation knows when the run had GNSS (after its dropouts and its gate), not only when the bag
had it."""

from __future__ import annotations

from collections.abc import Sequence
from pathlib import Path

import numpy as np

from slam.errors import SlamError
from slam.gnss.fixes import GnssMeasurement
from slam.io.atomic import atomic_path

GNSS_USED = "gnss_used.csv"
HEADER = "stamp,east,north,up"


def write_gnss_used(path: Path, measurements: Sequence[GnssMeasurement]) -> None:
    """One row per fix in the graph (a header only when there was none)."""
    rows = np.array([[m.stamp, *m.enu] for m in measurements]).reshape(-1, 4)
    with atomic_path(path) as tmp:
        np.savetxt(
            tmp, rows, fmt=["%.9f"] + ["%.4f"] * 3, delimiter=",", header=HEADER, comments=""
        )


def read_gnss_used(path: Path) -> np.ndarray:
    """(N,) the stamps of the fixes a run used, in time order."""
    try:
        rows = np.loadtxt(path, delimiter=",", skiprows=1, ndmin=2)
    except (OSError, ValueError) as exc:
        raise SlamError(f"{path}: not a {GNSS_USED} ({HEADER}): {exc}") from exc
    if rows.size and rows.shape[1] != 4:
        raise SlamError(f"{path}: expected the columns {HEADER}")
    return np.sort(rows[:, 0]) if rows.size else np.zeros(0)
