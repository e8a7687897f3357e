"""Validated configuration: pydantic sections loaded from YAML, unknown keys rejected and named."""

from __future__ import annotations

from pathlib import Path
from typing import Any, TypeVar

import yaml
from pydantic import BaseModel, ConfigDict, Field, ValidationError

from slam.config.gnss import GnssConfig
from slam.config.graph import GraphConfig, SubmapConfig
from slam.config.imu import ImuConfig
from slam.config.input import InputConfig, TimeFieldConfig
from slam.config.loops import LoopConfig
from slam.config.odometry import OdometryConfig
from slam.config.output import OutputConfig
from slam.config.section import ConfigDeprecation
from slam.errors import SlamError

M = TypeVar("M", bound=BaseModel)

__all__ = [
    "ConfigDeprecation",
    "GnssConfig",
    "GraphConfig",
    "ImuConfig",
    "InputConfig",
    "LoopConfig",
    "OdometryConfig",
    "OutputConfig",
    "SlamConfig",
    "SubmapConfig",
    "TimeFieldConfig",
    "load_config",
    "load_model",
    "write_config",
]


class SlamConfig(BaseModel):
    """The whole effective configuration of a run."""

    model_config = ConfigDict(extra="forbid")

    input: InputConfig = Field(default_factory=InputConfig)
    odometry: OdometryConfig = Field(default_factory=OdometryConfig)
    submaps: SubmapConfig = Field(default_factory=SubmapConfig)
    graph: GraphConfig = Field(default_factory=GraphConfig)
    gnss: GnssConfig = Field(default_factory=GnssConfig)
    imu: ImuConfig = Field(default_factory=ImuConfig)
    loops: LoopConfig = Field(default_factory=LoopConfig)
    output: OutputConfig = Field(default_factory=OutputConfig)


def describe_error(error: ValidationError, path: Path | str | None) -> str:
    """One line naming the file, the first bad key and why."""
    first = error.errors()[0]
    where = ".".join(str(part) for part in first["loc"]) or "<root>"
    reason = (
        "unknown key"
        if first["type"] == "extra_forbidden"
        else first["msg"].removeprefix("Value error, ")  # our validators' own words
    )
    more = f" (and {error.error_count() - 1} more)" if error.error_count() > 1 else ""
    return f"{path or 'config'}: {where}: {reason}{more}"


def read_yaml(path: Path | str, missing: str) -> Any:
    """A YAML file's content; a missing file (`missing` says what it should have been) or bad
    YAML is one line naming the file."""
    try:
        return yaml.safe_load(Path(path).read_text())
    except FileNotFoundError as exc:
        raise SlamError(f"{path}: {missing}") from exc
    except yaml.YAMLError as exc:
        raise SlamError(f"{path}: not valid YAML ({exc.__class__.__name__})") from exc


def load_config(path: Path | None = None, **overrides: dict) -> SlamConfig:
    """Defaults, then the YAML file, then per-section overrides (e.g. from command-line flags)."""
    return load_model(SlamConfig, path, **overrides)


def load_model(model: type[M], path: Path | None = None, **overrides: Any) -> M:
    """A config model: defaults, then the YAML file's keys, then the overrides that are set
    (command-line flags; a dict override sets keys of a section)."""
    data: dict = {}
    if path is not None:
        data = read_yaml(path, "no such config file") or {}
        if not isinstance(data, dict):
            raise SlamError(f"{path}: a config file must be a mapping of keys (or sections)")
    data = with_overrides(data, overrides)
    try:
        return model.model_validate(data)
    except ValidationError as exc:
        raise SlamError(describe_error(exc, path)) from exc


def with_overrides(data: dict, overrides: dict[str, Any]) -> dict:
    """`data` with the overrides that are set (not None); a dict sets the keys it names, down to
    any depth (`odometry={"advanced": {"threads": 2}}` keeps the file's other advanced keys)."""
    merged = dict(data)
    for key, value in overrides.items():
        if isinstance(value, dict):
            below = merged.get(key)
            given = with_overrides(below if isinstance(below, dict) else {}, value)
            if given:
                merged[key] = given
        elif value is not None:
            merged[key] = value
    return merged


def write_config(config: BaseModel, path: Path) -> None:
    """Write the effective config next to a result, so every result says how it was made."""
    from slam.io.atomic import atomic_path

    with atomic_path(path) as tmp:
        tmp.write_text(yaml.safe_dump(config.model_dump(mode="json"), sort_keys=False))
