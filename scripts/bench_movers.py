"""People and a second mower in the map: the share of the map's points by true class, with the
submaps' moving-voxel removal (submaps.advanced.remove_moving) on and off, and the accuracy.

Each point's class rides through the mapper in place of its intensity (submaps keep the first
point of a voxel, so a submap point's "intensity" is exactly its class); the map's share of a
class is counted over the map's voxels as `slam run` writes them (a voxel's share of a class is
the fraction of its points of that class). Without GNSS, start pose known (`--align start`).

    .venv/bin/python scripts/bench_movers.py SIM [SIM ...] --out /tmp/bench_movers
"""

from __future__ import annotations

import argparse
import dataclasses
import sys
from collections.abc import Iterable, Iterator
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from frontends.class_labels import simulator_labels  # noqa: E402
from scripts.bench_run import accuracy  # noqa: E402
from slam.config import load_config  # noqa: E402
from slam.graph.solve import NESTED_SECONDS  # noqa: E402
from slam.io.extrinsics import resolve_extrinsics  # noqa: E402
from slam.io.open_source import open_source  # noqa: E402
from slam.io.records import Record, Scan  # noqa: E402
from slam.io.source import ALL_KINDS, RecordKind, Source  # noqa: E402
from slam.io.trajectory_files import write_tum  # noqa: E402
from slam.mapper import Mapper, MapperResult  # noqa: E402
from slam.outputs.run_outputs import trajectory  # noqa: E402
from slam.sim.meta import apply_meta_defaults  # noqa: E402


class LabelledSource:
    """A simulated bag whose scans carry each point's class as their intensity."""

    def __init__(self, source: Source, labels: Path) -> None:
        self.source = source
        self.table, self.names, self.stamps = simulator_labels(labels)

    def __getattr__(self, name: str):  # path, format, stats, topics, duration
        return getattr(self.source, name)

    def records(self, kinds: Iterable[RecordKind] = ALL_KINDS) -> Iterator[Record]:
        for record in self.source.records(kinds):
            if isinstance(record, Scan):
                k = int(np.argmin(np.abs(self.stamps - record.stamp)))
                classes = self.table[k][record.source_index].astype(np.float64)
                record = dataclasses.replace(record, intensity=classes)
            yield record


def class_voxels(result: MapperResult, voxel: float, names: tuple[str, ...]) -> dict[str, float]:
    """Each class's count of the map's voxels (as assemble_map places and thins them)."""
    points = np.concatenate([s.in_frame(result.poses[s.anchor]) for s in result.submaps])
    classes = np.concatenate([s.intensity for s in result.submaps]).astype(np.int64)
    ijk = np.floor((points - points.min(axis=0)) / voxel).astype(np.int64)
    _, inverse, counts = np.unique(ijk, axis=0, return_inverse=True, return_counts=True)
    weight = 1.0 / counts[inverse.ravel()]  # each voxel counts once, split among its points
    total = np.bincount(classes, weights=weight, minlength=len(names))
    return {name: float(total[c]) for c, name in enumerate(names) if total[c] > 0}


def run(sim: Path, out: Path, remove_moving: bool) -> dict:
    config = load_config(None, submaps={"advanced": {"remove_moving": remove_moving}})
    config.gnss.enabled = False
    bag = sim / "run.bag"
    resolve_extrinsics(config, [bag])
    apply_meta_defaults(config, bag)
    with open_source([bag], config.input) as source:
        labelled = LabelledSource(source, sim / "labels.npz")
        result = Mapper(config).run(labelled)
    out.mkdir(parents=True, exist_ok=True)
    write_tum(trajectory(result.stamps, result.poses, "slam"), out / "trajectory_tum.txt")
    error = accuracy(out, sim / "reference_tum.txt", "start")["global_error"]["mean"]
    scans = len(result.stamps)
    per_scan = (
        sum(v for k, v in result.seconds.items() if k != "read" and k not in NESTED_SECONDS) / scans
    )
    return {
        "mean": error,
        "voxels": class_voxels(result, config.output.map_voxel_size, labelled.names),
        "submaps_ms": 1e3 * result.seconds["submaps"] / scans,
        "per_scan_ms": 1e3 * per_scan,
    }


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("sims", nargs="+", type=Path, help="`slam simulate` folders")
    parser.add_argument("--out", type=Path, default=Path("/tmp/bench_movers"))
    parser.add_argument("--off", action="store_true", help="also run with remove_moving off")
    args = parser.parse_args()
    shown = ("dynamic", "vegetation", "pole", "panel", "ground")
    print("map voxels by class: share of the map (count)")
    print(
        f"{'simulation':16s} {'removal':>7s} {'mean (m)':>9s} "
        + " ".join(f"{n:>18s}" for n in shown)
        + f" {'map voxels':>10s} {'submaps ms/scan':>15s} {'mapper ms/scan':>14s}"
    )
    for sim in args.sims:
        for remove in (True, False) if args.off else (True,):
            r = run(sim, args.out / f"{sim.name}_{'on' if remove else 'off'}", remove)
            voxels = r["voxels"]
            total = sum(voxels.values())
            print(
                f"{sim.name:16s} {'on' if remove else 'off':>7s} {r['mean']:9.4f} "
                + " ".join(
                    f"{voxels.get(n, 0.0) / total:8.2%} ({voxels.get(n, 0.0):7.0f})" for n in shown
                )
                + f" {total:10.0f} {r['submaps_ms']:15.1f} {r['per_scan_ms']:14.1f}",
                flush=True,
            )


if __name__ == "__main__":
    main()
