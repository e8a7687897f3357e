"""Config section for what a run writes besides the trajectory."""

from __future__ import annotations

from typing import ClassVar

from pydantic import BaseModel, ConfigDict, Field

from slam.config.section import ADVANCED, Section


class OutputAdvanced(BaseModel):
    """The top-down picture's resolution."""

    model_config = ConfigDict(extra="forbid")

    topdown_cell: float = Field(default=0.1, gt=0, description="m: map_topdown.png cell")


class OutputConfig(Section):
    """The map's resolution and the top-down picture's."""

    key: ClassVar[str] = "output"

    map_voxel_size: float = Field(default=0.1, gt=0, description="m: map.ply downsampling")
    plots: bool = Field(default=True, description="write map_topdown.png")
    advanced: OutputAdvanced = Field(default_factory=OutputAdvanced, description=ADVANCED)
