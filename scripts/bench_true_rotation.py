"""Whether a better gyro could pay for the ground: the serpentine mapped with every odometry
step's rotation taken from the simulator's truth (a gyro without error, held in the refinement),
unfiltered and with the ground removed exactly.

`bench_run.py` lets a filter preset cost at most 10% of `none`'s mean error. Without GNSS, a perfect
ground filter (the simulator's labels, `bench_run.py --oracles ground`) costs more than that on
every serpentine tried. If the ground's cost were the heading the scans lose, true rotations
would close the gap; this prints both pairs side by side, from the same bag in the same run.

    .venv/bin/python scripts/bench_true_rotation.py --out /tmp/true_rotation           # ~40 min
    .venv/bin/python scripts/bench_true_rotation.py --out /tmp/true_rotation --seed 3

A run already in `--out` (its run.json written: `slam run` writes it last) is scored again, not
repeated; delete the folder after changing the mapper.
"""

from __future__ import annotations

import argparse
import subprocess
import sys
from pathlib import Path

import numpy as np
from bench_run import ROOT, SLAM, _oracle, accuracy, false_closures, simulate
from scipy.spatial.transform import Slerp

from slam.io.trajectory_files import read_trajectory

CHILD = "--true-rotations"  # the script runs itself as `slam` with the truth's rotations
HELD = 1e-5  # rad: the refinement's rotation prior per step; the truth's rotation is kept


def map_with_true_rotations(truth: Path, slam_args: list[str]) -> None:
    """`slam` with the odometry's rotations replaced by the truth's (in this process only)."""
    import slam.mapper
    from slam.cli import main
    from slam.odometry.registration import Odometry

    reference = read_trajectory(truth)
    slerp = Slerp(reference.stamps, reference.orientations)
    span = reference.stamps[[0, -1]]

    class TrueRotationOdometry(Odometry):
        """Every predicted step's rotation is the truth's between the two pose instants."""

        def __init__(self, config, sweep_period: float = 0.1) -> None:
            knobs = config.advanced.model_copy(update={"motion_prior_rotation": HELD})
            held = config.model_copy(update={"advanced": knobs})
            super().__init__(held, sweep_period)

        def register(self, scan, prediction=None, rotation_only=False):
            if prediction is not None and self._last_stamp is not None:
                a, b = slerp(np.clip([self._last_stamp, self.pose_stamp(scan)], *span))
                prediction = prediction.copy()
                prediction[:3, :3] = (a.inv() * b).as_matrix()
            return super().register(scan, prediction, rotation_only)

    slam.mapper.Odometry = TrueRotationOdometry
    sys.argv = ["slam", *slam_args]
    main()


def main() -> None:
    if sys.argv[1:2] == [CHILD]:  # one run of `slam`, with true rotations
        map_with_true_rotations(Path(sys.argv[2]), sys.argv[3:])
        return
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--out", type=Path, required=True)
    parser.add_argument("--seed", type=int, default=None, help="simulator seed (default: its own)")
    args = parser.parse_args()
    args.out.mkdir(parents=True, exist_ok=True)
    sim = args.out / "sim_serpentine_high"
    bag = simulate(sim, "serpentine_high", None, "park", args.seed)
    truth = sim / "reference_tum.txt"
    filters = {"none": [], "labels -ground": ["--filter", str(_oracle(args.out, sim, "ground"))]}
    rotations = {  # label: (run folder prefix, the command that maps)
        "the mapper's own": ("own", SLAM),
        "true (held)": ("true", [sys.executable, str(Path(__file__).resolve()), CHILD, str(truth)]),
    }
    print("serpentine high, no GNSS: mean error (m) and closures (false)")
    print(f"{'rotations':18s} {'none':>16s} {'labels -ground':>24s}")
    results = {}
    for label, (prefix, mapper) in rotations.items():
        cells, means = [], []
        for name, extra in filters.items():
            run = args.out / f"{prefix}_{name.split()[-1].strip('-')}"
            if not (run / "run.json").exists():
                command = [*mapper, "run", str(bag), "--out", str(run), "--no-gnss", *extra]
                subprocess.run(command, check=True, cwd=ROOT, stdout=subprocess.DEVNULL)
            means.append(accuracy(run, truth, "start")["global_error"]["mean"])
            found, false = false_closures(run, truth)
            cost = f" ({means[-1] / means[0] - 1:+.0%})" if len(means) > 1 else ""
            cells.append(f"{means[-1]:.3f}{cost} {found} ({false})")
        print(f"{label:18s} {cells[0]:>16s} {cells[1]:>24s}")
        results[label] = means
    own_none = results["the mapper's own"][0]
    best = min(ground for _, ground in results.values())
    print(
        f"best without the ground against the mapper's own none: {best:.3f} "
        f"({best / own_none - 1:+.0%}; goal for a filter <= +10%)"
    )


if __name__ == "__main__":
    main()
