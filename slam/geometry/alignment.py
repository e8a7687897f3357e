"""Aligning an estimate to a reference: none, known start pose, SE(3) or 4-DoF Umeyama.

The Umeyama solution is written here, not taken from evo's `umeyama_alignment`: evo is GPL-3.0,
an optional extra that the core never imports. Both give the same rotation (to 1e-12, a test
checks it); ours takes 9 ms on 1e5 points where evo's takes 0.31 s, and it also aligns a drive
along a line, which evo refuses.
"""

from __future__ import annotations

from typing import Literal

import numpy as np
from scipy.spatial.transform import Rotation

from slam.geometry.trajectory import Trajectory

AlignMode = Literal["none", "start", "se3", "4dof"]
ALIGN_MODES: tuple[str, ...] = ("none", "start", "se3", "4dof")


COLLINEAR = 1e-6  # second to first singular value of the covariance below which a drive is a line


def collinear(src: np.ndarray, dst: np.ndarray) -> bool:
    """True when the epochs lie on a line (one row driven straight): the rotation about it is
    then not determined by the data (evo's Umeyama refuses: "Degenerate covariance rank")."""
    cov = (dst - dst.mean(axis=0)).T @ (src - src.mean(axis=0))
    s = np.linalg.svd(cov, compute_uv=False)
    return bool(s[1] <= COLLINEAR * s[0])


def umeyama(src: np.ndarray, dst: np.ndarray) -> tuple[Rotation, np.ndarray]:
    """Rotation R and translation t minimizing sum |R src + t - dst|^2 (Umeyama 1991, no scale).
    On a line, the smallest rotation that turns the one line onto the other: none about it."""
    mu_s, mu_d = src.mean(axis=0), dst.mean(axis=0)
    cov = (dst - mu_d).T @ (src - mu_s) / len(src)
    u, sv, vt = np.linalg.svd(cov)
    if collinear(src, dst):
        if sv[0] == 0.0:  # a standstill: nothing to turn
            return Rotation.identity(), mu_d - mu_s
        r, _ = Rotation.align_vectors(u[:, :1].T, vt[:1])
        return r, mu_d - r.apply(mu_s)
    s = np.eye(3)
    if np.linalg.det(u) * np.linalg.det(vt) < 0:
        s[2, 2] = -1
    r = u @ s @ vt
    return Rotation.from_matrix(r), mu_d - r @ mu_s


def yaw_translation(src: np.ndarray, dst: np.ndarray) -> tuple[Rotation, np.ndarray]:
    """The best rotation about z and translation (4 degrees of freedom), in closed form."""
    mu_s, mu_d = src.mean(axis=0), dst.mean(axis=0)
    a, b = src - mu_s, dst - mu_d
    yaw = np.arctan2(
        np.sum(a[:, 0] * b[:, 1] - a[:, 1] * b[:, 0]), np.sum(a[:, 0] * b[:, 0] + a[:, 1] * b[:, 1])
    )
    r = Rotation.from_euler("z", yaw)
    return r, mu_d - r.apply(mu_s)


def alignment(
    est: Trajectory, ref: Trajectory, mode: AlignMode, first_seconds: float | None = None
) -> tuple[Rotation, np.ndarray]:
    """The transform that maps the (already associated) estimate onto the reference.

    `start`: the estimate's first pose is put on the reference's first pose (the position only
    where either has no orientation); `se3`/`4dof`: least squares on all epochs, or on the first
    `first_seconds` of them.
    """
    if mode == "none":
        return Rotation.identity(), np.zeros(3)
    if mode == "start":
        if est.orientations is not None and ref.orientations is not None:
            r = ref.orientations[0] * est.orientations[0].inv()
        else:
            r = Rotation.identity()
        return r, ref.positions[0] - r.apply(est.positions[0])
    use = np.ones(len(est), bool)
    if first_seconds is not None:
        use = est.stamps <= est.stamps[0] + first_seconds
        if use.sum() < 3:
            raise ValueError(f"fewer than 3 epochs in the first {first_seconds} s to align on")
    solve = umeyama if mode == "se3" else yaw_translation
    return solve(est.positions[use], ref.positions[use])


def align(
    est: Trajectory, ref: Trajectory, mode: AlignMode, first_seconds: float | None = None
) -> Trajectory:
    r, t = alignment(est, ref, mode, first_seconds)
    return est.transformed(r, t)
