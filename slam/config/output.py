"""Config section for what a run writes besides the trajectory."""

from __future__ import annotations

from typing import ClassVar

from pydantic import BaseModel, ConfigDict, Field, field_validator

from slam.config.section import ADVANCED, Section


class OutputAdvanced(BaseModel):
    """The top-down picture's resolution; the GIS export's CRS and raster cell."""

    model_config = ConfigDict(extra="forbid")

    topdown_cell: float = Field(default=0.1, gt=0, description="m: map_topdown.png cell")
    export_crs: str | None = Field(
        default=None,
        description="projected CRS of export/ (e.g. EPSG:32633); null: the UTM zone of the GNSS origin",
    )
    export_cell: float = Field(default=0.1, ge=0.01, description="m: export/ raster cell")

    @field_validator("export_crs")
    @classmethod
    def _known_crs(cls, text: str | None) -> str | None:
        if text is not None:
            from slam.errors import SlamError
            from slam.export.georef import parse_crs  # pyproj loads its database only if asked

            try:
                parse_crs(text, flag="")
            except SlamError as exc:
                raise ValueError(str(exc)) from None
        return text


class OutputConfig(Section):
    """The map's resolution and the top-down picture's."""

    key: ClassVar[str] = "output"

    map_voxel_size: float = Field(default=0.1, gt=0, description="m: map.ply downsampling")
    plots: bool = Field(default=True, description="write map_topdown.png")
    export: bool = Field(
        default=False, description="write export/: map.laz and GeoTIFF rasters for GIS tools"
    )
    advanced: OutputAdvanced = Field(default_factory=OutputAdvanced, description=ADVANCED)
