"""Every preset shipped in configs/ loads through the loader that reads it: mapper configs,
filter chains, simulator configs and study specs (with the simulator configs and slam config
they name). A key renamed in the code must be renamed in every preset too."""

from __future__ import annotations

from pathlib import Path

import pytest

from frontends.chain import chain_spec
from frontends.registry import available
from slam.config import SlamConfig, load_config
from slam.sim.config import SimConfig, sim_config
from slam.study.spec import load_spec

CONFIGS = Path(__file__).resolve().parents[3] / "configs"
PRESETS = sorted(CONFIGS.rglob("*.yaml"))
KINDS = ("filters", "simulator", "studies")


def _ids(path: Path) -> str:
    return str(path.relative_to(CONFIGS))


def test_every_preset_has_a_loader_here() -> None:
    """A new folder of presets must be added to this file, not silently left out."""
    assert PRESETS, CONFIGS
    folders = {p.parent.name for p in PRESETS if p.parent != CONFIGS}
    assert folders == set(KINDS)
    assert {p.name for p in PRESETS if p.parent == CONFIGS} == {"default.yaml"}


@pytest.mark.parametrize("path", PRESETS, ids=_ids)
def test_every_preset_validates(path: Path) -> None:
    kind = path.parent.name if path.parent != CONFIGS else "slam"
    if kind == "slam":
        assert isinstance(load_config(path), SlamConfig)
    elif kind == "filters":
        entries = chain_spec(path)
        assert entries
        filters = available()
        for entry in entries:  # validated, not built: an optional extra may be missing here
            params = {k: v for k, v in entry.items() if k != "name"}
            filters[entry["name"]].Config.model_validate(params)
    elif kind == "simulator":
        assert isinstance(sim_config(path, {}), SimConfig)
    else:
        spec = load_spec(path)  # its filter chains are checked as it loads
        assert spec.folder is not None
        for bag in spec.bags:
            if bag.simulate is not None:
                assert isinstance(sim_config(spec.folder / bag.simulate, {}), SimConfig)
        if spec.config is not None:
            load_config(spec.folder / spec.config)


def test_default_preset_equals_the_built_in_defaults() -> None:
    assert load_config(CONFIGS / "default.yaml") == SlamConfig()
