"""Config sections for the factor graph and its submaps."""

from __future__ import annotations

from typing import Literal

from pydantic import BaseModel, ConfigDict, Field


class SubmapConfig(BaseModel):
    """Consecutive scans grouped by distance travelled; what the map and the loop closer use."""

    model_config = ConfigDict(extra="forbid")

    distance: float = Field(default=10.0, gt=0, description="m travelled per submap")
    voxel_size: float = Field(default=0.1, gt=0, description="m: submap point downsampling")


class GraphConfig(BaseModel):
    """How the pose graph is solved, and how firmly the first pose is held."""

    model_config = ConfigDict(extra="forbid")

    optimizer: Literal["lm", "isam2"] = Field(
        default="lm", description="batch Levenberg-Marquardt at the end, or iSAM2 incrementally"
    )
    max_iterations: int = Field(default=100, ge=1)
    prior_sigma_translation: float = Field(
        default=0.001, gt=0, description="m: the first pose's prior without GNSS (start known)"
    )
    prior_sigma_rotation: float = Field(default=0.0001, gt=0, description="rad, idem")
    gnss_prior_sigma_translation: float = Field(
        default=10.0, gt=0, description="m: the first pose's prior when GNSS places the map"
    )
    gnss_prior_sigma_yaw: float = Field(
        default=0.5, gt=0, description="rad: idem, about the vertical"
    )
    gnss_prior_sigma_tilt: float = Field(
        default=0.01, gt=0, description="rad: idem, roll and pitch (from gravity or the start)"
    )
