"""The lever-arm check on synthetic drives: fixes of an antenna at the true lever arm, odometry
that drifts slowly; the check must name the lever arm that fits where the heading turns, and
stay quiet where it fits or where the drive cannot tell."""

from __future__ import annotations

import numpy as np
from scipy.spatial.transform import Rotation

from slam.gnss.fixes import GnssMeasurement
from slam.gnss.lever_check import check_lever_arm

TRUE_LEVER = np.array([-0.3, 0.0, 0.6])
WRONG_LEVER = np.array([0.1, 0.0, 0.6])  # 0.4 m off along x
RATE = 10.0  # Hz, scans and fixes
SPEED = 1.0  # m/s
SPACING = 4.5  # m between corridors


def _path(turns: bool) -> tuple[np.ndarray, np.ndarray]:
    """Positions (N, 3) and headings (N,): 25 m east, with `turns` a U-turn into the next
    corridor and 25 m west, then a U-turn back."""
    steps = [(0.0, 25.0)]  # (curvature, length)
    if turns:
        half_turn = np.pi * SPACING / 2
        steps += [(2 / SPACING, half_turn), (0.0, 25.0), (-2 / SPACING, half_turn), (0.0, 10.0)]
    ds = SPEED / RATE
    curvature = np.concatenate([np.full(int(round(n / ds)), k) for k, n in steps])
    heading = np.concatenate([[0.0], np.cumsum(curvature[:-1] * ds)])
    xy = np.cumsum(np.stack([np.cos(heading), np.sin(heading)], axis=1) * ds, axis=0)
    return np.column_stack([xy, np.zeros(len(xy))]), heading


def _drive(turns: bool, seed: int = 0) -> tuple[np.ndarray, list[GnssMeasurement]]:
    """Odometry poses (drifting by up to 0.1 m, placed 0.5 m off) and the RTK fixes (1.5 cm noise)
    of the antenna at TRUE_LEVER, halfway between scans."""
    rng = np.random.default_rng(seed)
    positions, heading = _path(turns)
    rotations = Rotation.from_euler("z", heading[:, None]).as_matrix()
    truth = np.tile(np.eye(4), (len(heading), 1, 1))
    truth[:, :3, :3], truth[:, :3, 3] = rotations, positions
    t = np.arange(len(heading)) / RATE
    drift = np.column_stack([0.1 * np.sin(t / 40), 0.05 * t / t[-1], 0.02 * np.cos(t / 30)])
    odometry = truth.copy()
    odometry[:, :3, 3] += drift + [0.5, -0.2, 0.1]
    antenna = np.einsum("nij,j->ni", rotations, TRUE_LEVER) + positions
    fixes = []
    for k in range(len(t) - 1):
        enu = 0.5 * (antenna[k] + antenna[k + 1]) + rng.normal(0.0, 0.015, 3)
        fixes.append(GnssMeasurement(t[k] + 0.05, enu, np.eye(3) * 0.015**2, k, 0.5))
    return odometry, fixes


def test_a_wrong_lever_arm_is_named_with_the_one_that_fits() -> None:
    odometry, fixes = _drive(turns=True)
    check = check_lever_arm(odometry, fixes, WRONG_LEVER)
    assert check.verdict == "does not fit"
    assert check.heading_span > 170
    assert np.linalg.norm(check.fitting - TRUE_LEVER) < 0.05
    assert check.summary()["identifiable"] == ["x", "y"]  # flat: the height is not told
    assert check.fitting[2] == WRONG_LEVER[2]  # ... and kept as configured
    assert check.warnings() == [
        "gnss.lever_arm [0.1, 0, 0.6] does not fit the fixes: they fit [-0.3, 0, 0.6] "
        f"(heading-dependent residuals of {check.heading_residual:.2f} m); "
        "set gnss.lever_arm: [-0.3, 0, 0.6]"
    ]


def test_the_right_lever_arm_fits_quietly() -> None:
    odometry, fixes = _drive(turns=True)
    check = check_lever_arm(odometry, fixes, TRUE_LEVER)
    assert check.verdict == "fits"
    assert np.linalg.norm(check.correction) < 0.02
    assert check.warnings() == []


def test_a_straight_drive_cannot_tell() -> None:
    odometry, fixes = _drive(turns=False)
    check = check_lever_arm(odometry, fixes, WRONG_LEVER)
    assert check.verdict == "not identifiable"
    assert check.heading_span < 1
    assert check.summary()["fitted"] == [None, None, None]
    assert check.warnings() == []
