"""The refinement's motion prior: firmer sideways and up than along the vehicle's chord, never
looser than along it, isotropic where no wheels hold the vehicle; and the predicted step of a
sensor mounted off the point the vehicle turns about swings sideways about that point."""

from __future__ import annotations

import gtsam
import numpy as np
import pytest

from slam.config.odometry import OdometryAdvanced, OdometryConfig
from slam.odometry.registration import Odometry


def step(yaw: float, x: float = 0.09) -> np.ndarray:
    return gtsam.Pose3.Expmap(np.array([0.0, 0.0, yaw, x, 0.0, 0.0])).matrix()


PREVIOUS = gtsam.Pose3(gtsam.Rot3.Yaw(1.0), gtsam.Point3(5.0, -2.0, 0.3)).matrix()


def prior(config: OdometryConfig, guess: np.ndarray):
    return Odometry(config)._motion_prior(PREVIOUS, guess, rotation_only=False)


def test_across_the_chord_the_prior_is_the_lateral_sigma() -> None:
    config = OdometryConfig(
        advanced=OdometryAdvanced(forward_axis=(1.0, 0.0, 0.0), motion_prior_lateral=0.001)
    )
    held = prior(config, step(0.004))
    assert held.sigma_translation == config.advanced.motion_prior_translation
    assert held.sigma_lateral == config.advanced.motion_prior_lateral
    # the chord of a yaw of 0.004 from a heading of 1 rad, in the map frame
    np.testing.assert_allclose(held.forward, [np.cos(1.002), np.sin(1.002), 0.0], atol=1e-12)
    loose = OdometryConfig(
        advanced=OdometryAdvanced(forward_axis=(1.0, 0.0, 0.0), motion_prior_lateral=0.01)
    )
    assert prior(loose, step(0.004)).sigma_lateral == loose.advanced.motion_prior_translation


def test_a_sensor_ahead_of_the_axle_swings_sideways_in_a_turn() -> None:
    """A vehicle turning 0.1 rad on the spot about its axle, 1 m behind the sensor: the sensor
    moves 0.1 m sideways (and 5 mm back), which the prediction keeps, with the axle configured
    and while it is not yet known; with the sensor configured as the axle it is projected away."""
    turn = gtsam.Pose3(gtsam.Rot3.Yaw(0.1), gtsam.Point3(0.0, 0.0, 0.0))
    axle = gtsam.Pose3(gtsam.Rot3(), gtsam.Point3(-1.0, 0.0, 0.0))
    sensor_step = (axle * turn * axle.inverse()).matrix()
    assert sensor_step[1, 3] == pytest.approx(np.sin(0.1))

    def guessed(wheel_origin: tuple[float, float, float] | None) -> np.ndarray:
        knobs = OdometryAdvanced(forward_axis=(1.0, 0.0, 0.0), wheel_origin=wheel_origin)
        return Odometry(OdometryConfig(advanced=knobs))._guess(sensor_step)

    np.testing.assert_allclose(guessed((-1.0, 0.0, 0.0)), sensor_step, atol=1e-12)
    np.testing.assert_allclose(guessed(None), sensor_step, atol=1e-12)
    assert abs(guessed((0.0, 0.0, 0.0))[1, 3]) < 0.006  # only the chord's share of the 5 mm back


@pytest.mark.parametrize(
    "config",
    [
        OdometryConfig(
            advanced=OdometryAdvanced(
                forward_axis=(1.0, 0.0, 0.0), nonholonomic=False, motion_prior_lateral=0.001
            )
        ),
        OdometryConfig(
            advanced=OdometryAdvanced(forward_axis=(1.0, 0.0, 0.0), motion_prior_lateral=None)
        ),
        OdometryConfig(
            advanced=OdometryAdvanced(motion_prior_lateral=0.001)
        ),  # the forward axis is not learnt yet
    ],
)
def test_without_wheels_or_an_axis_the_prior_is_isotropic(config: OdometryConfig) -> None:
    held = prior(config, step(0.004))
    assert held.sigma_lateral is None
    np.testing.assert_allclose(held.weight()[3:, 3:], np.eye(3) / 0.005**2)
