"""The GNSS factor at a fix's exact time: the antenna position interpolated between the two scan
nodes around the fix, with the lever arm.

On a node it is GTSAM's own `GPSFactorArm`. Between nodes it is a two-node
factor whose residual is `(1 - a) T_i(l) + a T_j(l) - z`, the antenna positions of both nodes
blended by the time fraction `a`: over one 0.1 s sweep interval this differs from interpolating on
SE(3) by well under a millimetre, and its Jacobians are exact and cheap.
"""

from __future__ import annotations

import gtsam
import numpy as np

from slam.graph.robust import robust


def _antenna(pose: gtsam.Pose3, lever: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Antenna position of a pose, and its 3x6 Jacobian in GTSAM's (rotation, translation) order."""
    jacobian = np.zeros((3, 6), order="F")
    point = pose.transformFrom(lever, jacobian, np.zeros((3, 3), order="F"))
    return np.asarray(point), jacobian


def gnss_factor(
    key_a: int,
    key_b: int,
    alpha: float,
    enu: np.ndarray,
    lever: np.ndarray,
    noise: gtsam.noiseModel.Base,
) -> gtsam.NonlinearFactor:
    """A factor pulling the antenna at time fraction `alpha` between `key_a` and `key_b` onto
    `enu`; at alpha 0 or 1 (a fix on a node, see `snap_time`) it is GTSAM's `GPSFactorArm`."""
    enu = np.asarray(enu, dtype=np.float64)
    lever = np.asarray(lever, dtype=np.float64)
    if alpha <= 0.0 or key_a == key_b:
        return gtsam.GPSFactorArm(key_a, enu, lever, noise)
    if alpha >= 1.0:
        return gtsam.GPSFactorArm(key_b, enu, lever, noise)

    def error(
        factor: gtsam.CustomFactor, values: gtsam.Values, jacobians: list | None
    ) -> np.ndarray:
        pa, ja = _antenna(values.atPose3(key_a), lever)
        pb, jb = _antenna(values.atPose3(key_b), lever)
        if jacobians is not None:
            jacobians[0] = (1 - alpha) * ja
            jacobians[1] = alpha * jb
        return (1 - alpha) * pa + alpha * pb - enu

    return gtsam.CustomFactor(noise, [key_a, key_b], error)


def gnss_noise(covariance: np.ndarray, kernel: str, width: float) -> gtsam.noiseModel.Base:
    """Gaussian from the fix's covariance (variances), under a robust kernel whose width is in
    standard deviations (the residual it sees is whitened)."""
    gaussian = gtsam.noiseModel.Gaussian.Covariance(np.asarray(covariance, dtype=np.float64))
    return robust(gaussian, kernel, width)
