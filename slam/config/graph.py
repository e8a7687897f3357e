"""Config sections for the factor graph and its submaps."""

from __future__ import annotations

from typing import ClassVar, Literal

from pydantic import BaseModel, ConfigDict, Field

from slam.config.section import ADVANCED, Section


class SubmapAdvanced(BaseModel):
    """How far a submap reaches and how finely its points are kept."""

    model_config = ConfigDict(extra="forbid")

    distance: float = Field(default=10.0, gt=0, description="m travelled per submap")
    voxel_size: float = Field(default=0.1, gt=0, description="m: submap point downsampling")
    remove_moving: bool = Field(
        default=True,
        description="drop the voxels that other scans see through far more often than they hit "
        "(people, vehicles)",
    )


class SubmapConfig(Section):
    """Consecutive scans grouped by distance travelled; what the map and the loop closer use."""

    key: ClassVar[str] = "submaps"

    advanced: SubmapAdvanced = Field(default_factory=SubmapAdvanced, description=ADVANCED)


class GraphAdvanced(BaseModel):
    """The solver's iterations and the first pose's priors."""

    model_config = ConfigDict(extra="forbid")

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


class GraphConfig(Section):
    """How the pose graph is solved, and how firmly the first pose is held."""

    key: ClassVar[str] = "graph"

    optimizer: Literal["lm", "isam2"] = Field(
        default="lm", description="batch Levenberg-Marquardt at the end, or iSAM2 incrementally"
    )
    advanced: GraphAdvanced = Field(default_factory=GraphAdvanced, description=ADVANCED)
