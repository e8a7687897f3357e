"""On a simulated drive with walkers and a second mower, the submaps built on the true poses lose
most of the movers' voxels and keep the vegetation, the poles and the panels. The sweeps are not
deskewed (each is placed at its middle), which smears thin things by the sweep's motion: a harder
case than the mapper's deskewed scans."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from frontends.class_labels import simulator_labels
from slam.config.graph import SubmapAdvanced
from slam.graph.submaps import SubmapBuilder
from slam.io.open_source import open_source
from slam.io.trajectory_files import read_trajectory
from slam.sim.config import SimConfig
from slam.sim.simulation import simulate


@pytest.fixture(scope="module")
def sim_crowd(tmp_path_factory: pytest.TempPathFactory) -> Path:
    config = SimConfig.model_validate(
        {
            "drive": {"seconds": 5.0},
            "vegetation": {"level": "high"},
            "lidar": {"columns": 512},
            "movers": {"walkers": 4, "vehicles": 1},
            "seed": 4,
        }
    )
    out = tmp_path_factory.mktemp("sim_crowd")
    simulate(config, out)
    return out


def submap_classes(sim: Path, remove_moving: bool) -> np.ndarray:
    """The true class of every submap point, the submaps built on the true sensor poses."""
    table, _, stamps = simulator_labels(sim / "labels.npz")
    truth = read_trajectory(sim / "reference_tum.txt")
    builder = SubmapBuilder(SubmapAdvanced(remove_moving=remove_moving))
    with open_source([sim / "run.bag"]) as source:
        for i, scan in enumerate(source.records(["scan"])):
            middle = scan.sweep_start + 0.05  # the sweep's middle: what the points are seen from
            k = int(np.argmin(np.abs(truth.stamps - middle)))
            pose = np.eye(4)
            pose[:3, :3] = truth.orientations[k].as_matrix()
            pose[:3, 3] = truth.positions[k]
            labels = table[int(np.argmin(np.abs(stamps - scan.stamp)))][scan.source_index]
            builder.add(i, pose, scan.points, labels.astype(np.float64))
    return np.concatenate([s.intensity for s in builder.finish()]).astype(int)


def test_movers_leave_the_submaps_vegetation_poles_and_panels_stay(sim_crowd: Path) -> None:
    names = simulator_labels(sim_crowd / "labels.npz")[1]
    on, off = (
        np.bincount(submap_classes(sim_crowd, r), minlength=len(names)) for r in (True, False)
    )
    dynamic = names.index("dynamic")
    assert off[dynamic] > 500  # the movers are in view
    assert on[dynamic] <= 0.3 * off[dynamic]
    for kept, share in (("vegetation", 0.95), ("panel", 0.97), ("pole", 0.95)):
        c = names.index(kept)
        assert on[c] >= share * off[c], kept
