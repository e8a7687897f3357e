"""A study spec (YAML): which bags, pre-filters, GNSS scenarios and seeds to cross, and how to
evaluate. Relative paths in it are taken from the spec file's folder, so a spec travels with its
data."""

from __future__ import annotations

from pathlib import Path
from typing import Literal

from pydantic import BaseModel, ConfigDict, Field, ValidationError, model_validator

from frontends.chain import chain_from_names, split_names
from slam.config import describe_error, read_yaml
from slam.errors import SlamError


class _Entry(BaseModel):
    model_config = ConfigDict(extra="forbid")


class BagEntry(_Entry):
    """A recorded bag (or a folder of bags), or a drive for the simulator to make."""

    name: str | None = Field(default=None, description="label in the tables (default: the stem)")
    path: Path | None = Field(
        default=None, description="bag file, ROS2 bag folder or folder of bags"
    )
    simulate: Path | None = Field(default=None, description="simulator config (configs/simulator/)")
    seconds: float | None = Field(default=None, gt=0, description="simulated duration override")
    columns: int | None = Field(default=None, description="simulated LiDAR columns override")
    reference: Path | None = Field(
        default=None,
        description="TUM/KITTI reference; default: reference_tum.txt beside the bag, else its GNSS",
    )

    @model_validator(mode="after")
    def _one_source(self) -> BagEntry:
        if (self.path is None) == (self.simulate is None):
            raise ValueError("give exactly one of 'path' and 'simulate'")
        return self


class GnssEntry(_Entry):
    """A GNSS scenario; `outages` expands into one scenario per outage length."""

    name: str
    gnss: bool = Field(default=True, description="false: the mapper gets no GNSS at all")
    dropout: list[str] = Field(
        default_factory=list,
        description="`--gnss-dropout` rules; {rows} stands for the bag's rows.geojson",
    )
    outside: str | None = Field(
        default=None, description="GNSS only outside this region: 'rows' or a .geojson file"
    )
    outages: list[float] = Field(
        default_factory=list,
        description="s: one scenario per outage length, each from outage_start",
    )
    outage_start: float = Field(default=30.0, ge=0, description="s after the first scan")
    periodic: str | None = Field(default=None, description="P/D: every P s, D s without GNSS")


class StudySpec(_Entry):
    name: str
    description: str = ""
    bags: list[BagEntry] = Field(min_length=1)
    seeds: list[int] | None = Field(
        default=None, description="simulator seeds (simulated bags only; default: the config's)"
    )
    filters: list[str] = Field(
        default_factory=lambda: ["none"],
        description="presets, filter names or filter files; a comma joins a chain",
        min_length=1,
    )
    gnss: list[Literal["none", "all"] | GnssEntry] = Field(
        default_factory=lambda: ["all"], min_length=1
    )
    config: Path | None = Field(default=None, description="slam config for every cell")
    align: Literal["auto", "none", "start", "se3", "4dof"] = Field(
        default="auto", description="auto: none for a run placed by GNSS, else start"
    )
    cell_plots: bool = Field(default=False, description="each cell's own map and degeneracy plots")
    folder: Path = Field(default=Path("."), exclude=True)  # where relative paths start

    def resolve(self, path: Path | str) -> Path:
        """A path from the spec, relative to the spec's folder."""
        p = Path(path).expanduser()
        return p if p.is_absolute() else (self.folder / p).resolve()


def load_spec(path: Path) -> StudySpec:
    data = read_yaml(path, "no such study spec")
    if not isinstance(data, dict):
        raise SlamError(f"{path}: a study spec is a mapping (name, bags, filters, gnss, ...)")
    try:
        spec = StudySpec.model_validate(data)
    except ValidationError as exc:
        raise SlamError(describe_error(exc, path)) from exc
    spec.folder = Path(path).resolve().parent
    _check_filters(spec, path)
    return spec


def _check_filters(spec: StudySpec, path: Path) -> None:
    """Every pre-filter must exist with valid parameters: a misspelt name is refused before any
    cluster starts, rather than found by each of its cells in turn."""
    for i, label in enumerate(spec.filters):
        try:
            chain_from_names(split_names(label))
        except SlamError as exc:
            raise SlamError(f"{path}: filters.{i} '{label}': {exc}") from exc
