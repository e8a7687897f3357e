"""The mapper in the field, with one default config: hillside drives with rough ground and spot
turns, sparse and fast sensors, people and a second mower, a wrong IMU set-up, and the flat row.

Every hillside drive is the `field_high` or `field_low` simulator preset: a 6%/4% grade, a mower
shaking on rough ground (0.015 rad) and spinning in place at each row end, a serpentine over three
corridors and back over the start, the IMU turned 180° in the housing and the antenna on a mast,
both published on /tf_static and read from there (no extrinsics in the config). The start pose is
known where there is no GNSS (`--align start`).

    .venv/bin/python scripts/bench_field.py --out /tmp/bench_field  # ~2 hours, ~45 GB of bags
    .venv/bin/python scripts/bench_field.py --out /tmp/bench_field --cases "hillside high, no GNSS"
    .venv/bin/python scripts/bench_field.py --out /tmp/seed7 --seed 7      # drives not tuned on
    .venv/bin/python scripts/bench_field.py --out /tmp/filters --filters --cases --no-checks \
        --seconds 100                              # the filter presets against their oracles
"""

from __future__ import annotations

import argparse
import json
import subprocess
import sys
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
import yaml

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from scripts.bench_run import (  # noqa: E402
    PRESET_COST,
    ROOT,
    SLAM,
    _oracle,
    accuracy,
    false_closures,
    sh,
    slam_run,
    verdict,
)
from slam.geometry.alignment import alignment  # noqa: E402
from slam.io.trajectory_files import read_trajectory  # noqa: E402
from slam.outputs.ply import read_map_ply  # noqa: E402

PRESETS = ROOT / "configs" / "simulator"
SIMULATIONS = {  # name: (simulator preset, extra `slam simulate` flags)
    "hillside high": ("field_high", []),
    "hillside low": ("field_low", []),
    "hillside high, 32x512": ("field_high", ["--beams", "32", "--columns", "512"]),
    "hillside low, crowd": ("field_low", ["--walkers", "4", "--vehicles", "1"]),
    "hillside high, 2 m/s 20 Hz": (
        "field_high",
        ["--speed", "2", "--rate", "20", "--columns", "512"],
    ),
    # its first 100 s, with imu.time_offset: 0.015 (two corridors, four spins)
    "hillside high, IMU 15 ms late": ("field_high", ["--seconds", "100"]),
    "row high": ("row_high", []),
}
WRONG_ROTATIONS = {  # a configured input.imu_rotation (x, y, z, w) that the IMU is not mounted by
    "90° about z": [0.0, 0.0, 0.7071068, 0.7071068],
    "180° about z": [0.0, 0.0, 0.0, 1.0],  # the Ouster's IMU, taken as aligned with the LiDAR
    "180° about x": [1.0, 0.0, 0.0, 0.0],
}
IMU_LATE = 0.015  # s, the simulated IMU time offset
OFFSET_TOLERANCE = 0.002  # s
CROWD_COST = 0.10  # the crowd may cost this fraction of the same drive's mean without it
DYNAMIC_SHARE = 0.01  # of the map's points
FILTER_DRIVES = ("hillside high", "hillside low")  # the presets run on these, without GNSS
REMOVED_CLASSES = {  # filter preset: the simulated classes it aims to remove, for its oracle
    "crop_ground": "ground",
    "ransac_ground": "ground",
    "patchwork": "ground",
    "min_height": "ground",
    "panel_pole": "none,ground,vegetation,rail,fence",  # keeps only panels and poles
}  # the others (none, dbscan, voxel_outlier) aim at noise: their oracle is the unfiltered run
RETENTION_GOALS = {"vegetation": (None, 0.05), "panel": (0.95, None), "pole": (0.85, None)}


@dataclass(frozen=True)
class Target:
    mean: float | None = None
    final: float | None = None
    per_second: float | None = None  # horizontal, per-second RMSE
    vertical: float | None = 0.05  # RMS of the vertical error
    closures: bool = False  # closures must be found (and none may be false, always)


@dataclass(frozen=True)
class Case:
    sim: str
    gnss: str  # "none" or "ends" (GNSS only outside the rows)
    target: Target


CASES = {
    "hillside high, no GNSS": Case("hillside high", "none", Target(0.05, None, 0.005, 0.05, True)),
    "hillside low, no GNSS": Case("hillside low", "none", Target(0.05, None, 0.005, 0.05, True)),
    "hillside high, GNSS at row ends": Case(
        "hillside high", "ends", Target(0.01, None, None, 0.03)
    ),
    "hillside low, GNSS at row ends": Case("hillside low", "ends", Target(0.01, None, None, 0.03)),
    "hillside high, 32x512, no GNSS": Case("hillside high, 32x512", "none", Target(0.10)),
    "hillside low, crowd, no GNSS": Case("hillside low, crowd", "none", Target()),
    "hillside high, 2 m/s 20 Hz, no GNSS": Case("hillside high, 2 m/s 20 Hz", "none", Target(0.08)),
    "row high, no GNSS": Case("row high", "none", Target(0.05, 0.10)),
}


@dataclass
class Bench:
    args: argparse.Namespace
    bags: dict[str, Path] = field(default_factory=dict)

    def folder(self, sim: str) -> Path:
        return self.args.out / ("sim_" + _slug(sim))

    def bag(self, sim: str) -> Path:
        """The simulation's bag, simulated the first time a case asks for it."""
        if sim not in self.bags:
            out = self.folder(sim)
            if not (out / "meta.json").exists():
                preset, flags = SIMULATIONS[sim]
                config = self.sim_config(sim, preset)
                seed = ["--seed", str(self.args.seed)] if self.args.seed is not None else []
                seconds = ["--seconds", str(self.args.seconds)] if self.args.seconds else []
                sh([*SLAM, "simulate", str(out), "--config", str(config), *flags, *seed, *seconds])
            self.bags[sim] = out / "run.bag"
        return self.bags[sim]

    def sim_config(self, sim: str, preset: str) -> Path:
        """The preset, with the IMU stamped late for the time-offset drive."""
        path = PRESETS / f"{preset}.yaml"
        if sim != "hillside high, IMU 15 ms late":
            return path
        data = yaml.safe_load(path.read_text())
        data["simulator"].setdefault("imu", {})["time_offset"] = IMU_LATE
        late = self.args.out / f"{_slug(sim)}.yaml"
        late.parent.mkdir(parents=True, exist_ok=True)
        late.write_text(yaml.safe_dump(data))
        return late

    def truth(self, sim: str) -> Path:
        return self.folder(sim) / "reference_tum.txt"

    def run(self, name: str, sim: str, gnss: str, *extra: str) -> tuple[Path, dict]:
        flags = (
            ["--no-gnss"]
            if gnss == "none"
            else ["--gnss-dropout", f"region:{self.folder(sim) / 'rows.geojson'}"]
        )
        out = self.args.out / _slug(name)
        return out, slam_run(self.bag(sim), out, *flags, *extra)


def accuracy_table(bench: Bench) -> dict[str, dict]:
    """One line per case against its targets; returns each case's metrics."""
    print(
        f"{'case':38s} {'mean (m)':>16s} {'final (m)':>16s} {'per-s horiz':>16s} "
        f"{'vertical RMS':>16s} {'closures (false)':>17s} {'steps replaced':>15s}"
    )
    results = {}
    for name, case in CASES.items():
        if name not in bench.args.cases:
            continue
        run, report = bench.run(name, case.sim, case.gnss)
        m = accuracy(run, bench.truth(case.sim), "start" if case.gnss == "none" else "none")
        g = m["global_error"]
        vertical = float(np.sqrt(max(g["3d"]["rmse"] ** 2 - g["horizontal"]["rmse"] ** 2, 0.0)))
        found, false = false_closures(run, bench.truth(case.sim))
        t = case.target
        closures_ok = false == 0 and (found > 0 or not t.closures)
        results[name] = {"mean": g["mean"], "run": run, "report": report}
        print(
            f"{name:38s} {verdict(g['mean'], t.mean)} {verdict(g['final'], t.final)} "
            f"{verdict(m['per_second']['horizontal'], t.per_second)} "
            f"{verdict(vertical, t.vertical)} {found:>10d} ({false}) {'ok' if closures_ok else 'NO'}"
            f" {report['counts'].get('kiss_icp_jumps', 0):>12d}"
        )
    return results


def crowd_check(bench: Bench, results: dict[str, dict]) -> None:
    """The crowd's cost against the same drive without it, and the map's share of points where
    the movers went that the drive without them does not have there."""
    crowd, quiet = "hillside low, crowd, no GNSS", "hillside low, no GNSS"
    if crowd not in results or quiet not in results:
        return
    cost = results[crowd]["mean"] / results[quiet]["mean"] - 1
    share = dynamic_share(
        bench.folder(CASES[crowd].sim),
        results[crowd]["run"],
        bench.folder(CASES[quiet].sim),
        results[quiet]["run"],
    )
    print(
        f"crowd (4 walkers, a second mower): mean {cost:+.0%} against the same drive without "
        f"them (goal <= +{CROWD_COST:.0%}: {'met' if cost <= CROWD_COST else 'NOT met'}); "
        f"map points of moving things {share:.2%} (goal <= {DYNAMIC_SHARE:.0%}: "
        f"{'met' if share <= DYNAMIC_SHARE else 'NOT met'})"
    )


def dynamic_share(crowd_sim: Path, crowd_run: Path, quiet_sim: Path, quiet_run: Path) -> float:
    """Map points in the space the movers swept (0.3-2.0 m above their ground), beyond what the
    same park's map without movers holds there, as a share of the crowd map's points."""
    movers = np.genfromtxt(crowd_sim / "movers.csv", delimiter=",", names=True, dtype=None)
    cell = 0.2
    reach = 0.8  # m around a mover's centre: a walker's width, a mower's half length, a margin
    swept: dict[tuple[int, int], float] = {}
    offsets = np.arange(-reach, reach + 1e-9, cell)
    for x, y, ground in zip(movers["x"], movers["y"], movers["z"], strict=True):
        for dx in offsets:
            for dy in offsets:
                if dx * dx + dy * dy <= reach * reach:
                    swept[(int(np.floor((x + dx) / cell)), int(np.floor((y + dy) / cell)))] = ground

    def inside(sim: Path, run: Path) -> tuple[int, int]:
        points = map_in_truth_frame(sim, run)
        keys = np.floor(points[:, :2] / cell).astype(np.int64)
        ground = np.array([swept.get((int(a), int(b)), np.nan) for a, b in keys])
        height = points[:, 2] - ground
        return int(np.sum((height > 0.3) & (height < 2.0))), len(points)

    crowd_in, crowd_total = inside(crowd_sim, crowd_run)
    quiet_in, quiet_total = inside(quiet_sim, quiet_run)
    extra = crowd_in - quiet_in * crowd_total / max(quiet_total, 1)
    return max(extra, 0.0) / max(crowd_total, 1)


def map_in_truth_frame(sim: Path, run: Path) -> np.ndarray:
    """The run's map placed on the truth by its known start pose (the same alignment as the
    accuracy's)."""
    est = read_trajectory(run / "trajectory_tum.txt")
    ref = read_trajectory(sim / "reference_tum.txt")
    k = int(np.clip(np.searchsorted(ref.stamps, est.stamps[0]), 0, len(ref) - 1))
    rotation, shift = alignment(est, ref.subset(np.array([k])), "start")
    points, _ = read_map_ply(run / "map.ply")
    return rotation.apply(points) + shift


def filter_table(bench: Bench) -> None:
    """Each filter preset's mean error on the hillside drives without GNSS, against the oracle
    that removes exactly the classes the preset aims at; then panel_pole's class retention."""
    if not bench.args.filters:
        return
    presets = sorted(p.stem for p in (ROOT / "configs" / "filters").glob("*.yaml"))
    for sim in FILTER_DRIVES:
        score = score_filter(bench.bag(sim), "panel_pole") if sim == "hillside high" else None
        print(
            f"\nfilter presets on {sim}, no GNSS: the excess of each over the oracle for the "
            f"classes it removes (goal <= {PRESET_COST:.0%})"
        )
        print(
            f"{'preset':14s} {'oracle: labels -':34s} {'mean (m)':>9s} {'oracle (m)':>11s} "
            f"{'excess':>10s}"
        )
        oracles: dict[str | None, float] = {}
        for preset in ["none", *(p for p in presets if p != "none")]:
            classes = REMOVED_CLASSES.get(preset)
            mean = filter_mean(bench, sim, preset, preset)
            if preset == "none":
                oracles[None] = mean
            if classes not in oracles:
                chain = _oracle(bench.args.out, bench.folder(sim), classes)
                oracles[classes] = filter_mean(bench, sim, f"labels -{classes}", chain)
            excess = mean / oracles[classes] - 1
            print(
                f"{preset:14s} {classes or '(nothing: the unfiltered run)':34s} {mean:9.3f} "
                f"{oracles[classes]:11.3f} {excess:+7.0%} {'ok' if excess <= PRESET_COST else 'NO'}"
            )
        if score is not None:
            print(f"panel_pole's class retention on {sim} (slam score-filter): {retention(score)}")


def filter_mean(bench: Bench, sim: str, label: str, chain: str | Path) -> float:
    """The mean error of a run on `sim` without GNSS with the filter chain."""
    run, _ = bench.run(f"{sim}, filter {label}", sim, "none", "--filter", str(chain))
    return accuracy(run, bench.truth(sim), "start")["global_error"]["mean"]


def score_filter(bag: Path, preset: str) -> dict:
    """`slam score-filter`'s result for the preset on the simulated bag."""
    done = subprocess.run(
        [*SLAM, "score-filter", str(bag), "--config", preset, "--json"],
        cwd=ROOT, capture_output=True, text=True, check=True,
    )  # fmt: skip
    return json.loads(done.stdout)


def retention(score: dict) -> str:
    """Every class's kept share, with the RETENTION_GOALS verdicts."""
    cells = []
    for name, s in score["classes"].items():
        cell = f"{name} {s['kept']:.1%}"
        if name in RETENTION_GOALS:
            low, high = RETENTION_GOALS[name]
            ok = (low is None or s["kept"] >= low) and (high is None or s["kept"] <= high)
            goal = f">= {low:.0%}" if low is not None else f"<= {high:.0%}"
            cell += f" (goal {goal}: {'met' if ok else 'NOT met'})"
        cells.append(cell)
    return ", ".join(cells)


def imu_checks(bench: Bench) -> None:
    """A wrong imu_rotation must be named in one line; the IMU's 15 ms lateness estimated."""
    if not bench.args.checks:
        return
    sim = "hillside high"
    for label, quat in WRONG_ROTATIONS.items():
        config = bench.args.out / f"wrong_rotation_{_slug(label)}.yaml"
        config.write_text(yaml.safe_dump({"input": {"imu_rotation": quat, "max_scans": 900}}))
        out = bench.args.out / f"wrong_rotation_{_slug(label)}"
        done = subprocess.run(
            [*SLAM, "run", str(bench.bag(sim)), "--out", str(out), "--no-gnss", "--config", str(config)],
            cwd=ROOT, capture_output=True, text=True, check=True,
        )  # fmt: skip
        lines = [line for line in done.stderr.splitlines() if "does not fit" in line]
        print(
            f"imu_rotation wrong by {label}: "
            + (f"reported: {lines[0].strip()}" if lines else "NOT reported")
        )
    late = "hillside high, IMU 15 ms late"
    _, report = bench.run("imu 15 ms late", late, "none")
    estimate = imu_time_offset(report)
    # the estimate is what to add to the IMU's stamps: minus their lateness
    ok = estimate is not None and abs(estimate + IMU_LATE) <= OFFSET_TOLERANCE
    shown = "none" if estimate is None else f"{estimate * 1e3:+.1f} ms"
    print(
        f"IMU time offset: estimated {shown} for IMU stamps {IMU_LATE * 1e3:.0f} ms late "
        f"(goal {-IMU_LATE * 1e3:+.0f} ms within {OFFSET_TOLERANCE * 1e3:.0f} ms: "
        f"{'met' if ok else 'NOT met'})"
    )


def imu_time_offset(report: dict) -> float | None:
    """The run's estimate of the offset to add to the IMU's stamps, in seconds."""
    check = (report.get("setup_checks") or {}).get("imu_time_offset") or {}
    value = check.get("estimated")
    return None if value is None else float(value)


def parse_args() -> argparse.Namespace:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--out", type=Path, default=Path("/tmp/bench_field"))
    parser.add_argument("--seed", type=int, default=None, help="simulate every drive with it")
    parser.add_argument(
        "--cases", nargs="*", choices=list(CASES), default=list(CASES), metavar="CASE"
    )
    parser.add_argument(
        "--no-checks", dest="checks", action="store_false", help="skip the IMU set-up checks"
    )
    parser.add_argument(
        "--filters",
        action="store_true",
        help="the filter presets on the hillside drives against their oracles, and panel_pole's "
        "class retention",
    )
    parser.add_argument(
        "--seconds", type=float, default=None, help="shorter drives (default: each preset's whole)"
    )
    return parser.parse_args()


def main() -> None:
    args = parse_args()
    args.out.mkdir(parents=True, exist_ok=True)
    bench = Bench(args)
    results = accuracy_table(bench)
    crowd_check(bench, results)
    imu_checks(bench)
    filter_table(bench)


def _slug(name: str) -> str:
    return "".join(c if c.isalnum() else "_" for c in name).strip("_")


if __name__ == "__main__":
    main()
