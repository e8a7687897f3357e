"""Config section for GNSS factors: which fixes are used, how they are weighted and placed."""

from __future__ import annotations

from typing import Annotated, ClassVar, Literal

from pydantic import BaseModel, ConfigDict, Field

from slam.config.section import ADVANCED, Section
from slam.gnss.gate import MAX_SPEED, SPEED_SIGMAS

Latitude = Annotated[float, Field(ge=-90, le=90)]
Longitude = Annotated[float, Field(ge=-180, le=180)]


class GnssAdvanced(BaseModel):
    """How fixes are weighted, snapped to scans and robustified, and how they set the heading."""

    model_config = ConfigDict(extra="forbid")

    correlation_time: float = Field(
        default=10.0,
        ge=0,
        description="s: fixes closer than this share their error; their variance is inflated so "
        "that together they weigh as one (an RTK receiver's error wanders over seconds)",
    )
    speed_sigmas: float = Field(
        default=SPEED_SIGMAS,
        ge=0,
        description="slack of the speed gate in standard deviations of the two fixes' positions",
    )
    default_std: float = Field(
        default=1.0, gt=0, description="m: std used when a fix reports no covariance"
    )
    min_std: float = Field(
        default=0.005, gt=0, description="m: floor on the reported std (receivers are optimistic)"
    )
    kernel: Literal["huber", "cauchy", "none"] = Field(default="cauchy")
    kernel_width: float = Field(
        default=2.0, gt=0, description="robust kernel width in standard deviations"
    )
    heading_distance: float = Field(
        default=10.0, gt=0, description="m of good fixes that set the map-to-ENU yaw"
    )
    snap_time: float = Field(
        default=0.001, ge=0, description="s: a fix this close to a scan is put on that node"
    )
    max_gap: float = Field(
        default=0.5, gt=0, description="s: a fix farther than this from any scan is rejected"
    )


class GnssConfig(Section):
    """NavSatFix to local ENU factors: gates, weights, robust kernel, lever arm."""

    key: ClassVar[str] = "gnss"

    enabled: bool = Field(default=True, description="use GNSS fixes when the input has them")
    origin: tuple[Latitude, Longitude, float] | None = Field(
        default=None,
        description="ENU origin lat, lon, alt; null = the first good fix that agrees with the others",
    )
    lever_arm: tuple[float, float, float] | None = Field(
        default=None,
        description="m: antenna in the LiDAR frame; null = the bag's /tf_static, a simulator's "
        "meta.json, else 0",
    )
    min_status: int = Field(
        default=0, ge=-1, le=2, description="lowest NavSatStatus used: 0 fix, 1 SBAS, 2 GBAS/RTK"
    )
    max_std: float = Field(
        default=0.1,
        gt=0,
        description="m: fixes with a larger horizontal std are rejected (RTK float reports "
        "~0.15 m but is often off by half a metre, and slowly)",
    )
    max_speed: float = Field(
        default=MAX_SPEED,
        gt=0,
        description="m/s: a fix farther from the majority of the fixes than this speed reaches "
        "(plus speed_sigmas of their std) is rejected as unreachable; a mower may set 5 (a car needs up to 40)",
    )
    dropout: list[str] = Field(
        default_factory=list, description="outage specs, e.g. time:30-90, region:rows.geojson"
    )
    advanced: GnssAdvanced = Field(default_factory=GnssAdvanced, description=ADVANCED)
