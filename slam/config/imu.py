"""Config section for IMU factors: the IMU's mounting, its noise model and the priors it needs.

The defaults suit an Ouster OS1's internal 6-axis IMU (an ICM-20948-class MEMS part): its datasheet
white noise is about 2.6e-4 rad/s/sqrt(Hz) (0.015 deg/s/sqrt(Hz)) for the gyro and 2.3e-3
m/s^2/sqrt(Hz) (230 ug/sqrt(Hz)) for the accelerometer; we assume twice that, for the vibration of a
vehicle on rough ground and for the error of holding each sample over its interval.
"""

from __future__ import annotations

from typing import Any, ClassVar

from pydantic import BaseModel, ConfigDict, Field, model_validator

from slam.config.section import ADVANCED, Section


class ImuAdvanced(BaseModel):
    """The IMU's noise model, its keyframes and the priors on its first bias and velocity."""

    model_config = ConfigDict(extra="forbid")

    keyframe_interval: float = Field(
        default=1.0,
        gt=0,
        description="s between the nodes that carry velocity and bias (an IMU factor spans one "
        "interval: long enough that the odometry's jitter is small against the motion)",
    )
    gyro_noise: float = Field(
        default=5e-4,
        gt=0,
        description="rad/s/sqrt(Hz): gyro white noise (ICM-20948: 2.6e-4, doubled)",
    )
    accel_noise: float = Field(
        default=5e-3,
        gt=0,
        description="m/s^2/sqrt(Hz): accelerometer white noise (ICM-20948: 2.3e-3, doubled)",
    )
    gyro_bias_walk: float = Field(
        default=2e-5, gt=0, description="rad/s^2/sqrt(Hz): random walk of the gyro bias"
    )
    accel_bias_walk: float = Field(
        default=5e-4, gt=0, description="m/s^3/sqrt(Hz): random walk of the accelerometer bias"
    )
    integration_sigma: float = Field(
        default=1e-4,
        gt=0,
        description="m/s/sqrt(Hz): noise of integrating velocity into position (keeps the "
        "preintegrated covariance well conditioned)",
    )
    gyro_bias_sigma: float = Field(
        default=0.05,
        gt=0,
        description="rad/s: prior on the first gyro bias (a MEMS gyro's turn-on offset is a few "
        "deg/s; the LiDAR's rotations pin it down)",
    )
    accel_bias_sigma: float = Field(
        default=0.2,
        gt=0,
        description="m/s^2: prior on the first accelerometer bias (a MEMS part's offset is tens "
        "of mg)",
    )
    velocity_sigma: float = Field(
        default=0.1,
        gt=0,
        description="m/s: prior on the first node's velocity, per axis (its value comes from "
        "finite differences of the odometry)",
    )
    gravity_factors: bool = Field(
        default=True,
        description="hold each second's tilt to the accelerometer's gravity, with its bias "
        "estimated (without the IMU factors: they hold it already); the odometry's pitch and "
        "roll drift otherwise, and a milliradian is 0.1 m of height 100 m further",
    )
    gravity_sigma: float = Field(
        default=0.01,
        gt=0,
        description="m/s per axis: noise of a gravity factor, the velocity change over two "
        "one-second spans that the accelerometer and the odometry must agree on (0.01 m/s "
        "of it is a milliradian of tilt)",
    )
    gravity: float | None = Field(
        default=None,
        gt=0,
        description="m/s^2: local gravity; null = measured from the accelerometer at the start, "
        "which also absorbs its vertical bias and scale error",
    )


class ImuConfig(Section):
    """Preintegrated IMU factors between keyframe poses, with a bias that drifts slowly."""

    key: ClassVar[str] = "imu"

    enabled: bool = Field(
        default=False,
        description="IMU factors in the graph (opt-in: where the odometry's rotation errs for a "
        "moment in a fast turn, its positions already compensate, and the IMU's correct rotation "
        "then bends them; measured in scripts/bench_run.py)",
    )
    translation: tuple[float, float, float] | None = Field(
        default=None,
        description="m: IMU origin in the LiDAR frame; null = the bag's /tf_static, a "
        "simulator's meta.json imu_offset, else 0 (the rotation is input.imu_rotation)",
    )
    advanced: ImuAdvanced = Field(default_factory=ImuAdvanced, description=ADVANCED)

    @model_validator(mode="before")
    @classmethod
    def _no_gravity_window(cls, data: Any) -> Any:
        """imu.gravity_window measured what input.advanced.gravity_window does, over another
        span: an old config that sets it is told where the one window lives."""
        if isinstance(data, dict) and "gravity_window" in data:
            raise ValueError(
                "gravity_window was removed: input.advanced.gravity_window is the one window (s) "
                "of accelerometer readings averaged to measure gravity"
            )
        return data
