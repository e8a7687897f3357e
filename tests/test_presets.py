from __future__ import annotations

from pathlib import Path

import pytest

from slam.config import SlamConfig, load_config

CONFIGS = Path(__file__).resolve().parents[1] / "configs"


@pytest.mark.parametrize("path", sorted(CONFIGS.glob("*.yaml")), ids=lambda p: p.name)
def test_every_preset_validates(path: Path) -> None:
    assert isinstance(load_config(path), SlamConfig)


def test_default_preset_equals_the_built_in_defaults() -> None:
    assert load_config(CONFIGS / "default.yaml") == SlamConfig()
