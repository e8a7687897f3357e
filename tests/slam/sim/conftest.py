from __future__ import annotations

from pathlib import Path

import pytest

from slam.sim.config import SimConfig
from slam.sim.simulation import SimulationResult, simulate


def small_config(**sections) -> SimConfig:
    base = {
        "lidar": {"columns": 512},
        "drive": {"seconds": 12.0},
        "vegetation": {"level": "high"},
        "seed": 4,
    }
    for key, value in sections.items():
        if isinstance(value, dict):
            base.setdefault(key, {}).update(value)
        else:
            base[key] = value
    return SimConfig.model_validate(base)


@pytest.fixture(scope="session")
def row_sim(tmp_path_factory: pytest.TempPathFactory) -> tuple[SimConfig, SimulationResult]:
    """A 12 s row drive in high vegetation: standstill, then into the corridor."""
    config = small_config()
    out = tmp_path_factory.mktemp("row_sim")
    return config, simulate(config, Path(out))
