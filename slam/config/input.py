"""Config section for reading data: which topics, and how to read per-point time."""

from __future__ import annotations

from typing import ClassVar, Literal

from pydantic import BaseModel, ConfigDict, Field

from slam.config.section import ADVANCED, Section

IDENTITY_ROTATION = (0.0, 0.0, 0.0, 1.0)


class TimeFieldConfig(BaseModel):
    """An explicit per-point time field, for clouds whose driver we do not recognise."""

    model_config = ConfigDict(extra="forbid")

    name: str = Field(description="PointCloud2 field holding the per-point time")
    scale: float = Field(gt=0, description="seconds per unit of the field (1e-9 for nanoseconds)")
    absolute: bool = Field(
        default=False, description="true: absolute time; false: offset from the sweep start"
    )


class InputAdvanced(BaseModel):
    """How messages are read and ordered: the fields and timing a driver may leave ambiguous."""

    model_config = ConfigDict(extra="forbid")

    intensity_field: str | None = Field(
        default=None,
        description="PointCloud2 field used as intensity; null = reflectivity, intensity, "
        "reflectance or i, the first present",
    )
    sweep_period: float = Field(
        default=0.1,
        gt=0,
        description="sweep duration (s) when the cloud has no time field; with one, what tells "
        "its unit (a sweep's times span about this long)",
    )
    reorder_window: float = Field(
        default=1.0,
        ge=0,
        description="s: the longest a record is held to put header stamps in order across topics",
    )
    reorder_jitter: float = Field(
        default=0.05,
        ge=0,
        description="s: how far out of stamp order one topic's own messages may be recorded",
    )
    gravity_window: float = Field(
        default=0.5,
        gt=0,
        description="s of accelerometer readings averaged to measure gravity: its direction for "
        "each scan, its magnitude before the first (unless imu.advanced.gravity)",
    )
    imu_time_offset: float = Field(
        default=0.0,
        description="s added to every IMU stamp to put it on the LiDAR's clock, from the "
        "drivers' time synchronisation (run.json's setup_checks only tell that the clocks "
        "disagree)",
    )
    kitti_azimuth_time: bool = Field(
        default=True, description="KITTI: derive per-point time from the azimuth of the sweep"
    )


class InputConfig(Section):
    """Where the scans, IMU and GNSS come from. Topics left empty are found by message type."""

    key: ClassVar[str] = "input"

    scan_topic: str | None = Field(default=None, description="PointCloud2 or LaserScan topic")
    imu_topic: str | None = Field(default=None, description="sensor_msgs/Imu topic")
    gnss_topic: str | None = Field(default=None, description="sensor_msgs/NavSatFix topic")
    time_field: TimeFieldConfig | None = Field(
        default=None, description="override the detected per-point time field"
    )
    stamp_marks: Literal["start", "end"] = Field(
        default="start", description="which instant of the sweep header.stamp marks"
    )
    stamp_source: Literal["header", "record"] = Field(
        default="header",
        description="what stamps each message of a bag: its header.stamp, or the bag's record "
        "time (for a driver whose header stamps go backwards or repeat; a sweep then ends at "
        "its record time, and each topic is as late as it was recorded)",
    )
    imu_rotation: tuple[float, float, float, float] | None = Field(
        default=None,
        description="IMU frame to LiDAR frame rotation, quaternion x, y, z, w; null = the bag's "
        "/tf_static, a simulator's meta.json, else aligned (identity)",
    )
    max_scans: int | None = Field(
        default=None, ge=2, description="stop after this many scans (a quick look at a long bag)"
    )
    advanced: InputAdvanced = Field(default_factory=InputAdvanced, description=ADVANCED)
