"""Memory of `slam export` on a large synthetic map: the synthetic park (slam/export/synthetic.py)
repeated over a grid until the map holds --points points, written as a run folder's map.ply, then
exported in a child process whose peak RSS is reported, beside that of a small map's export.

    python scripts/bench_export.py --points 20000000
"""

from __future__ import annotations

import argparse
import json
import resource
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from slam.export.exporter import ExportOptions, export_map  # noqa: E402
from slam.export.run_map import run_map  # noqa: E402
from slam.export.synthetic import synthetic_park  # noqa: E402
from slam.outputs.map_json import write_map_json  # noqa: E402
from slam.outputs.ply import map_ply_dtype, write_map_ply_chunks  # noqa: E402

ORIGIN = (52.5, 13.4, 40.0)


def write_map(folder: Path, points: int) -> int:
    """A run folder whose map is copies of the synthetic park side by side; the points written."""
    park = synthetic_park()
    copies = max(1, int(np.ceil(points / len(park.points))))
    columns = int(np.ceil(np.sqrt(copies)))
    step = np.array([31.0, 21.0])
    dtype = map_ply_dtype(True, True)

    def chunks():
        for k in range(copies):
            shift = step * (k % columns, k // columns)
            chunk = np.empty(len(park.points), dtype)
            for d, name in enumerate("xy"):
                chunk[name] = park.points[:, d] + shift[d]
            chunk["z"] = park.points[:, 2]
            chunk["intensity"] = park.intensity
            chunk["time"] = 1.7e9 + k + np.linspace(0, 1, len(park.points), endpoint=False)
            yield chunk

    folder.mkdir(parents=True, exist_ok=True)
    total = copies * len(park.points)
    write_map_ply_chunks(folder / "map.ply", total, dtype, chunks())
    upper = np.r_[step * (columns, -(-copies // columns)), 2.0]
    write_map_json(
        folder / "map.json",
        frame="enu",
        origin=ORIGIN,
        voxel_size=0.1,
        points=np.array([[0.0, 0.0, -1.0], upper]),
    )
    return total


def child(run: Path, out: Path) -> None:
    """Export, then print the seconds and this process's peak RSS (MiB) as JSON."""
    t0 = time.perf_counter()
    export_map(run_map(run), out, ExportOptions(previews=False))
    peak = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024
    print(json.dumps({"seconds": time.perf_counter() - t0, "peak_rss_mib": peak}))


def measure(folder: Path, points: int, name: str) -> dict:
    t0 = time.perf_counter()
    written = write_map(folder / name, points)
    made = time.perf_counter() - t0
    result = subprocess.run(
        [sys.executable, __file__, "--child", str(folder / name), str(folder / f"{name}-out")],
        capture_output=True,
        text=True,
        check=True,
    )
    report = json.loads(result.stdout.strip().splitlines()[-1])
    laz = (folder / f"{name}-out" / "map.laz").stat().st_size / 2**20
    return {"points": written, "made_s": made, "laz_mib": laz, **report}


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--points", type=int, default=20_000_000)
    parser.add_argument("--small", type=int, default=500_000)
    parser.add_argument("--child", nargs=2, type=Path, help=argparse.SUPPRESS)
    args = parser.parse_args()
    if args.child:
        child(*args.child)
        return
    with tempfile.TemporaryDirectory() as scratch:
        rows = [
            measure(Path(scratch), n, f"map{k}") for k, n in enumerate((args.small, args.points))
        ]
    print("| points | export (s) | peak RSS (MiB) | map.laz (MiB) |")
    print("| ---: | ---: | ---: | ---: |")
    for r in rows:
        print(
            f"| {r['points']:,} | {r['seconds']:.1f} | {r['peak_rss_mib']:.0f} | {r['laz_mib']:.0f} |"
        )
    ratio = rows[1]["peak_rss_mib"] / rows[0]["peak_rss_mib"]
    print(f"{rows[1]['points'] / rows[0]['points']:.0f}x the points, {ratio:.2f}x the peak RSS")


if __name__ == "__main__":
    main()
