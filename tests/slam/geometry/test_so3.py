"""so3_log over the whole range of angles: the jump check takes it of deviations with no bound,
so a turn near pi must come out near pi, not as noise divided by sin(pi)."""

from __future__ import annotations

import numpy as np
from scipy.spatial.transform import Rotation

from slam.config.odometry import OdometryAdvanced, OdometryConfig
from slam.geometry.so3 import so3_exp, so3_log
from slam.odometry.registration import Odometry


def test_so3_log_inverts_exp_up_to_pi() -> None:
    rng = np.random.default_rng(3)
    axes = rng.normal(size=(40, 3))
    axes /= np.linalg.norm(axes, axis=1, keepdims=True)
    angles = [1e-10, 1e-3, 0.5, 2.0, 3.0, 3.1, np.pi - 1e-4, np.pi - 1e-7, np.pi - 1e-10]
    for axis in axes:
        for angle in angles:
            w = axis * angle
            matrix = Rotation.from_rotvec(w).as_matrix()
            np.testing.assert_allclose(so3_log(matrix), w, atol=1e-9, err_msg=f"|w| {angle}")
            np.testing.assert_allclose(so3_exp(w), matrix, atol=1e-12)


def test_so3_log_of_a_half_turn_is_a_half_turn() -> None:
    """At pi exactly both signs of the axis are right; the rotation must come back."""
    for axis in (np.eye(3)[2], np.array([1.0, 2.0, -2.0]) / 3.0):
        matrix = Rotation.from_rotvec(np.pi * axis).as_matrix()
        w = so3_log(matrix)
        assert abs(np.linalg.norm(w) - np.pi) < 1e-12
        np.testing.assert_allclose(np.abs(w), np.pi * np.abs(axis), atol=1e-7)
        np.testing.assert_allclose(so3_exp(w), matrix, atol=1e-12)


def test_a_half_turn_off_the_prediction_is_a_jump() -> None:
    odometry = Odometry(OdometryConfig(advanced=OdometryAdvanced(refine=False)))
    turned = np.diag([-1.0, -1.0, 1.0, 1.0])  # half a turn about z, exactly
    assert odometry._jumped(turned, np.eye(4), rotation_only=False)
