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


PIVOT = np.array([-0.5, 0.0, -1.0])  # the drive wheels' midpoint: behind and below the sensor


def _about_pivot(travel: float, rotvec, rng: np.random.Generator) -> np.ndarray:
    """The sensor's step (its frame at the start) for a vehicle that turns by `rotvec` about
    PIVOT while PIVOT travels `travel` m along the chord, measured with 1 mm of noise."""
    rot = Rotation.from_rotvec(rotvec)
    chord = Rotation.from_rotvec(np.asarray(rotvec) / 2).apply([1.0, 0.0, 0.0])
    # sensor = pivot frame ∘ (rot, chord·travel) ∘ pivot frame⁻¹, the pivot's frame at PIVOT
    translation = travel * chord + PIVOT - rot.apply(PIVOT) + rng.normal(0, 0.001, 3)
    return _step(translation, rotvec)


def _field_steps(rng: np.random.Generator) -> list[np.ndarray]:
    """A shaking drive down a row, a spin at its end, and the shaking drive back."""
    shaking = [
        _about_pivot(0.09, [*rng.normal(0, 0.01, 2), rng.normal(0, 0.003)], rng) for _ in range(150)
    ]
    spin = [_about_pivot(0.0, [0.0, 0.0, 0.1 * np.sin(np.pi * k / 31)], rng) for k in range(31)]
    return shaking + spin + shaking


def test_the_wheel_origin_is_learned_from_spins_and_shakes() -> None:
    """Spins place it along the forward axis, the roll of the shaking gives its height; the
    sideways part, which a spin's swing across the chord barely shows, stays at the sensor."""
    axis = ForwardAxis()
    steps = _field_steps(np.random.default_rng(5))
    for step in steps[:60]:
        axis.observe(step)
    assert np.all(axis.wheel.point() == 0.0)  # too little rotation yet: nothing is known
    for step in steps[60:]:
        axis.observe(step)
    np.testing.assert_allclose(axis.wheel.point(), PIVOT, atol=0.03)


def test_a_spin_keeps_its_swing_once_the_origin_is_learned_and_until_then() -> None:
    """A spin's step is held to its chord about the learned origin, which keeps the sensor's
    sideways swing and drops a slip; before any spin has shown the origin, the step is left as
    registered rather than held about the sensor, which would project the swing away."""
    rng = np.random.default_rng(8)
    spin = _about_pivot(0.0, [0.0, 0.0, 0.1], np.random.default_rng(0))
    slipped = spin.copy()
    slipped[1, 3] += 0.004  # the prediction slid sideways, as along a row
    fresh = ForwardAxis()
    for _ in range(40):
        fresh.observe(_about_pivot(0.09, [0.0, 0.0, rng.normal(0, 0.003)], rng))
    np.testing.assert_array_equal(fresh.along(slipped), slipped)
    about_sensor = ForwardAxis((1.0, 0.0, 0.0), wheel_origin=(0.0, 0.0, 0.0)).along(spin)
    assert abs(about_sensor[1, 3]) < 0.01 < spin[1, 3]  # the 5 cm swing lost
    learned = ForwardAxis()
    for step in _field_steps(rng):
        learned.observe(step)
    held = learned.along(slipped)
    np.testing.assert_allclose(held[:3, 3], spin[:3, 3], atol=0.003)
