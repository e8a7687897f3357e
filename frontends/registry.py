"""Every filter by name: the built-ins, plus third-party ones from the entry-point group
`solarslam.frontends`, so a user's package adds a filter without touching ours."""

from __future__ import annotations

from importlib.metadata import entry_points
from typing import Any

from pydantic import ValidationError

from frontends.base import Filter
from frontends.builtin import BUILTIN_FILTERS
from slam.errors import SlamError

ENTRY_POINT_GROUP = "solarslam.frontends"


def available() -> dict[str, type[Filter]]:
    """Name to filter class; a plug-in cannot shadow a built-in."""
    found: dict[str, type[Filter]] = {f.name: f for f in BUILTIN_FILTERS}
    for ep in entry_points(group=ENTRY_POINT_GROUP):
        if ep.name in found:
            continue
        try:
            cls = ep.load()
        except Exception as exc:  # a broken plug-in must not break the others
            raise SlamError(
                f"filter plug-in '{ep.name}' ({ep.value}) failed to load: {exc}"
            ) from exc
        if not (isinstance(cls, type) and issubclass(cls, Filter)):
            raise SlamError(
                f"filter plug-in '{ep.name}' ({ep.value}) is not a frontends.base.Filter"
            )
        found[ep.name] = cls
    return found


def get_filter(name: str, params: dict[str, Any] | None = None) -> Filter:
    """A configured filter; bad names and parameters are named in the error."""
    filters = available()
    if name not in filters:
        raise SlamError(f"unknown filter '{name}' (available: {', '.join(sorted(filters))})")
    cls = filters[name]
    try:
        config = cls.Config.model_validate(params or {})
    except ValidationError as exc:
        first = exc.errors()[0]
        where = ".".join(str(p) for p in first["loc"]) or name
        reason = "unknown key" if first["type"] == "extra_forbidden" else first["msg"]
        raise SlamError(f"filter '{name}': {where}: {reason}") from exc
    return cls(config)
