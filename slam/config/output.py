"""Config section for what a run writes besides the trajectory."""

from __future__ import annotations

from pydantic import BaseModel, ConfigDict, Field


class OutputConfig(BaseModel):
    """The map's resolution and the top-down picture's."""

    model_config = ConfigDict(extra="forbid")

    map_voxel_size: float = Field(default=0.1, gt=0, description="m: map.ply downsampling")
    topdown_cell: float = Field(default=0.1, gt=0, description="m: map_topdown.png cell")
    plots: bool = Field(default=True, description="write map_topdown.png")
