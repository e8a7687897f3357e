"""The forward axis: learned from the steps of a sensor mounted turned and tilted, and the
predicted step held to it (sideways and vertical slip dropped, an arc's chord kept)."""

from __future__ import annotations

import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from slam.odometry.forward_axis import ForwardAxis


def _step(translation, rotvec=(0.0, 0.0, 0.0)) -> np.ndarray:
    step = np.eye(4)
    step[:3, :3] = Rotation.from_rotvec(rotvec).as_matrix()
    step[:3, 3] = translation
    return step


def test_the_axis_is_learned_from_noisy_steps_forward_and_back() -> None:
    mount = Rotation.from_euler("zy", [30, -8], degrees=True)  # turned and pitched down
    forward = mount.inv().apply([1.0, 0.0, 0.0])  # the vehicle's x in the sensor frame
    rng = np.random.default_rng(3)
    axis = ForwardAxis()
    for k in range(60):
        speed = 0.1 if k < 40 else -0.08  # reversing does not flip the axis' meaning
        assert axis.axis() is None or k * 0.1 >= 2.0
        axis.observe(_step(speed * forward + rng.normal(0, 0.003, 3)))
    learned = axis.axis()
    assert learned is not None
    assert abs(learned @ forward) > 0.998


def test_a_held_step_drops_slip_and_keeps_the_arc_chord() -> None:
    axis = ForwardAxis((1.0, 0.0, 0.0))
    slipped = axis.along(_step([0.1, 0.004, -0.003]))
    np.testing.assert_allclose(slipped[:3, 3], [0.1, 0.0, 0.0], atol=1e-12)
    yaw = 0.2  # a turn: on a circle of radius r the chord is r (sin yaw, 1 - cos yaw)
    r = 0.5
    arc = _step([r * np.sin(yaw), r * (1 - np.cos(yaw)), 0.0], [0.0, 0.0, yaw])
    held = axis.along(arc)
    np.testing.assert_allclose(held, arc, atol=1e-12)


def test_nothing_is_held_until_the_axis_is_known_and_a_zero_axis_is_refused() -> None:
    axis = ForwardAxis()
    step = _step([0.1, 0.02, 0.0])
    np.testing.assert_array_equal(axis.along(step), step)
    with pytest.raises(ValueError, match="forward_axis"):
        ForwardAxis((0.0, 0.0, 0.0))
