"""A config section: the keys a user sets at its top level, the tuning knobs in its `advanced`
block, and the old top-level names of those knobs still accepted with a warning."""

from __future__ import annotations

import warnings
from typing import Any, ClassVar

from pydantic import BaseModel, ConfigDict, model_validator

ADVANCED = "tuning knobs only an expert changes (docs/configuration.md says what each does)"


class ConfigDeprecation(FutureWarning):
    """An old config key name that still works (a FutureWarning, so Python shows it by default)."""


class Section(BaseModel):
    """A section whose `advanced` field is a model of its tuning knobs; `key` is its name in the
    config file, used to name old keys in warnings and errors."""

    model_config = ConfigDict(extra="forbid")

    key: ClassVar[str]

    @model_validator(mode="before")
    @classmethod
    def _advanced_keys_at_top(cls, data: Any) -> Any:
        """The knobs' names at the section's top level keep working, with a warning."""
        advanced_model = cls.model_fields["advanced"].annotation
        assert isinstance(advanced_model, type) and issubclass(advanced_model, BaseModel)
        return move_into_advanced(cls.key, set(advanced_model.model_fields), data)


def move_into_advanced(section: str, knobs: set[str], data: Any) -> Any:
    """`data` with every top-level key in `knobs` moved into its `advanced` mapping, each
    move warned about once; a key given in both places is an error naming both."""
    if not isinstance(data, dict):
        return data
    legacy = [key for key in data if key in knobs]
    if not legacy:
        return data
    advanced = data.get("advanced")
    if isinstance(advanced, BaseModel):
        advanced = advanced.model_dump(exclude_unset=True)
    if advanced is None:
        advanced = {}
    if not isinstance(advanced, dict):
        return data  # the advanced field's own validation names what is wrong
    moved = {key: value for key, value in data.items() if key not in legacy}
    moved["advanced"] = dict(advanced)
    for key in legacy:
        old, new = f"{section}.{key}", f"{section}.advanced.{key}"
        if key in advanced:
            raise ValueError(f"{old} and {new} are both given: keep {new}")
        warnings.warn(
            f"config: {old} is {new}; the old name still works", ConfigDeprecation, stacklevel=2
        )
        moved["advanced"][key] = data[key]
    return moved
