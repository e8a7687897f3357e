"""Configuration of the solar-park simulator: park layout, terrain, vegetation, sensors, drive."""

from __future__ import annotations

from pathlib import Path
from typing import Any, Literal

import numpy as np
import yaml
from pydantic import BaseModel, ConfigDict, Field, ValidationError, model_validator
from scipy.spatial.transform import Rotation

from slam.bag_formats import BagFormat
from slam.errors import SlamError


class _Section(BaseModel):
    model_config = ConfigDict(extra="forbid")


class ParkConfig(_Section):
    """Rows of fixed-tilt tables along x (east); panels face south (-y)."""

    rows: int = Field(6, ge=1, description="number of table rows")
    row_length: float = Field(140.0, gt=5, description="m, length of each row along x")
    row_spacing: float = Field(4.5, gt=2.5, description="m, pitch between row centres")
    tilt_deg: float = Field(25.0, ge=0, le=45, description="panel tilt")
    panel_width: float = Field(2.0, gt=0.5, description="m, panel extent along its slope")
    low_edge: float = Field(0.8, gt=0.2, description="m above ground of the panel's low edge")
    table_length: float = Field(12.0, gt=1, description="m, one table along x")
    table_gap: float = Field(0.6, ge=0, description="m between tables")
    pole_pitch: float = Field(4.0, gt=0.5, description="m between poles along a table")
    pole_radius: float = Field(0.025, gt=0, description="m (poles are about 5 cm thick)")
    rail_radius: float = Field(0.03, gt=0, description="m, rails under the panels")
    fence: bool = Field(True, description="a chain-link fence around the park")
    fence_margin: float = Field(10.0, gt=1, description="m from the rows to the fence")
    fence_height: float = Field(2.0, gt=0.5)


# What `terrain: hillside` sets, unless the config gives the key itself.
HILLSIDE = {"slope_x": 0.06, "slope_y": 0.04, "undulation": 0.3, "wavelength": 18.0}


class GroundConfig(_Section):
    terrain: Literal["flat", "hillside"] = Field(
        "flat",
        description="flat: the slopes and undulation below; hillside: a 6% grade along the rows, "
        "4% across, 0.3 m undulations over 15-25 m",
    )
    slope_x: float = Field(0.01, description="mean gradient along x")
    slope_y: float = Field(0.02, description="mean gradient along y")
    undulation: float = Field(0.25, ge=0, description="m, amplitude of the gentle undulation")
    wavelength: float = Field(25.0, gt=2, description="m, its typical wavelength")
    roughness: float = Field(
        0.03, ge=0, description="m, std of the small-scale roughness (ruts, clods)"
    )
    roughness_scale: float = Field(0.4, gt=0.05, description="m, the roughness' correlation length")

    @model_validator(mode="after")
    def _hillside(self) -> GroundConfig:
        if self.terrain == "hillside":
            for key, value in HILLSIDE.items():
                if key not in self.model_fields_set:
                    setattr(self, key, value)
        return self


class VegetationConfig(_Section):
    level: Literal["none", "low", "high"] = "low"
    sway: float = Field(
        0.04, ge=0, description="relative change of canopy height from scan to scan"
    )


class MoversConfig(_Section):
    """People and other mowers moving through the park (slam/sim/movers.py)."""

    walkers: int = Field(0, ge=0, description="people walking the corridors and headlands")
    vehicles: int = Field(0, ge=0, description="other mowers driving the free corridors")
    walker_speed: float = Field(1.2, gt=0, description="m/s")
    vehicle_speed: float = Field(1.0, gt=0, description="m/s")


class LidarConfig(_Section):
    """Spinning LiDAR after the Ouster OS1-64."""

    beams: int = Field(64, ge=2, description="the OS1 comes with 32, 64 or 128")
    fov_up_deg: float = 16.6
    fov_down_deg: float = -16.6
    columns: Literal[512, 1024, 2048] = 1024
    rate_hz: float = Field(10.0, gt=0, description="sweeps per second (the OS1: 10 or 20)")
    range_noise: float = Field(0.02, ge=0, description="m, 1-sigma range noise")
    dropout: float = Field(0.01, ge=0, lt=1, description="probability of a lost return")
    max_range: float = Field(80.0, gt=1)
    min_range: float = Field(0.3, ge=0)
    mount_height: float = Field(1.0, gt=0.1, description="m above ground")
    topic: str = "/ouster/points"
    frame_id: str = "os_sensor"
    latency: float = Field(0.005, ge=0, description="s from the sweep end to the bag record")


class ImuConfig(_Section):
    rate_hz: float = Field(200.0, ge=100)
    gyro_noise: float = Field(2e-4, ge=0, description="rad/s/sqrt(Hz)")
    accel_noise: float = Field(2e-3, ge=0, description="m/s^2/sqrt(Hz)")
    gyro_bias: float = Field(2e-3, ge=0, description="rad/s, 1-sigma initial bias")
    accel_bias: float = Field(0.02, ge=0, description="m/s^2, 1-sigma initial bias")
    gyro_bias_walk: float = Field(1e-5, ge=0, description="rad/s^2/sqrt(Hz)")
    accel_bias_walk: float = Field(2e-4, ge=0, description="m/s^3/sqrt(Hz)")
    offset: tuple[float, float, float] = Field(
        (0.006, -0.012, 0.008), description="m, in the LiDAR frame"
    )
    rotation: tuple[float, float, float, float] | tuple[float, float, float] = Field(
        (0.0, 0.0, 0.0, 1.0),
        description="IMU frame to LiDAR frame: quaternion x, y, z, w, or roll, pitch, yaw in "
        "degrees (an Ouster's IMU: [0, 0, 180]); the readings are in the IMU frame",
    )
    time_offset: float = Field(
        0.0,
        ge=-0.5,
        le=0.5,
        description="s added to each IMU stamp: positive, the stamps are late (a sample taken "
        "at t is stamped t + time_offset)",
    )
    topic: str = "/ouster/imu"
    frame_id: str = "os_imu"

    @model_validator(mode="after")
    def _rotation_is_one(self) -> ImuConfig:
        if len(self.rotation) == 4 and not np.linalg.norm(self.rotation) > 1e-6:
            raise ValueError("imu.rotation: a quaternion x, y, z, w of nonzero length")
        return self

    def mounting(self) -> Rotation:
        """The IMU frame's rotation into the LiDAR frame."""
        if len(self.rotation) == 3:
            return Rotation.from_euler("xyz", self.rotation, degrees=True)
        return Rotation.from_quat(self.rotation)


class GnssConfig(_Section):
    rate_hz: float = Field(10.0, ge=1, le=20)
    origin: tuple[float, float, float] = Field(
        (48.3, 11.6, 480.0), description="lat, lon (deg), alt (m)"
    )
    lever_arm: tuple[float, float, float] = Field(
        (-0.25, 0.0, 0.35), description="antenna in the LiDAR frame, m"
    )
    model: Literal["park", "open"] = Field(
        "park",
        description="park: quality degrades near and under panels; open: RTK-fixed throughout",
    )
    time_to_fix: float = Field(
        4.0, ge=0, description="s of float after the sky opens before RTK fix"
    )
    topic: str = "/fix"
    frame_id: str = "gnss"


class DriveConfig(_Section):
    scenario: Literal["row", "serpentine"] = "row"
    speed: float = Field(0.9, gt=0, le=3, description="m/s cruising")
    turn_speed: float = Field(0.5, gt=0, description="m/s in turns (spot: crossing the headland)")
    turn: Literal["uturn", "spot"] = Field(
        "uturn",
        description="uturn: arcs around the row ends; spot: a zero-turn mower that stops and "
        "spins in place",
    )
    spin_rate: float = Field(60.0, gt=0, le=60, description="deg/s, peak yaw rate of a spin")
    vibration: float = Field(
        0.0,
        ge=0,
        le=0.02,
        description="rad, amplitude of the roll and pitch shaking on rough ground (3-7 Hz)",
    )
    pivot: tuple[float, float, float] | None = Field(
        None,
        description="m, in the LiDAR frame: the point the vehicle turns and tilts about (the "
        "drive wheels' midpoint, e.g. [-0.5, 0, -1.0]), which follows the path; a spin swings "
        "the sensor on a circle about it and the shaking sways it; null = the sensor itself",
    )
    seconds: float | None = Field(None, gt=0, description="duration; default: the whole scenario")
    standstill: float = Field(3.0, ge=0, description="s standing still at the start")
    corridor: int = Field(
        2, ge=0, description="corridor index to start in (between rows i and i+1)"
    )
    corridors: int = Field(
        2, ge=2, description="serpentine: corridors driven before returning over the start"
    )
    start_x: float = Field(-4.0, description="m, start position along x (rows start at 0)")
    wobble: float = Field(0.08, ge=0, description="m, amplitude of the steering wobble")
    wobble_period: float = Field(7.0, gt=0, description="m of travel per wobble")


class SimConfig(_Section):
    seed: int = 0
    format: BagFormat = "ros1"
    park: ParkConfig = Field(default_factory=ParkConfig)
    ground: GroundConfig = Field(default_factory=GroundConfig)
    vegetation: VegetationConfig = Field(default_factory=VegetationConfig)
    movers: MoversConfig = Field(default_factory=MoversConfig)
    lidar: LidarConfig = Field(default_factory=LidarConfig)
    imu: ImuConfig = Field(default_factory=ImuConfig)
    gnss: GnssConfig = Field(default_factory=GnssConfig)
    drive: DriveConfig = Field(default_factory=DriveConfig)
    tf_static: bool = Field(
        False,
        description="publish the mounting (LiDAR, IMU, GNSS antenna frames) on /tf_static, as "
        "the Ouster and GNSS drivers do",
    )

    @model_validator(mode="after")
    def _corridor_exists(self) -> SimConfig:
        last = self.drive.corridor + (
            self.drive.corridors - 1 if self.drive.scenario == "serpentine" else 0
        )
        if last > self.park.rows - 2:
            raise ValueError(
                f"drive.corridor {self.drive.corridor}: the park has corridors 0..{self.park.rows - 2}"
                + (
                    " and the serpentine needs drive.corridors of them"
                    if self.drive.scenario == "serpentine"
                    else ""
                )
            )
        return self


def sim_config(config: Path | None, overrides: dict[str, Any]) -> SimConfig:
    """Defaults, the YAML file (its `simulator:` section or the whole file), then the flags."""
    data: dict[str, Any] = {}
    if config is not None:
        try:
            loaded = yaml.safe_load(config.read_text()) or {}
        except (OSError, yaml.YAMLError) as exc:
            raise SlamError(f"{config}: cannot read the config ({exc.__class__.__name__})") from exc
        data = loaded.get("simulator", loaded) if isinstance(loaded, dict) else None
        if not isinstance(data, dict):
            raise SlamError(f"{config}: a simulator config must be a mapping")
    for dotted, value in overrides.items():
        if value is None:
            continue
        section, _, key = dotted.rpartition(".")
        target = data.setdefault(section, {}) if section else data
        target[key] = value
    try:
        return SimConfig.model_validate(data)
    except ValidationError as exc:
        first = exc.errors()[0]
        where = ".".join(str(p) for p in first["loc"]) or "config"
        reason = "unknown key" if first["type"] == "extra_forbidden" else first["msg"]
        raise SlamError(f"{config or 'simulator'}: {where}: {reason}") from exc
