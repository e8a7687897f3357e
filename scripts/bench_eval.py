#!/usr/bin/env python3
"""Evaluation speed: one hour of a 10 Hz estimate against a 10 Hz RTK reference, all metrics, no
plots (goal: under 2 s), with evo's own APE pipeline (associate, align, APE) timed in the same run
as the baseline."""

from __future__ import annotations

import argparse
import copy
import sys
import time
from pathlib import Path

import numpy as np
from scipy.spatial.transform import Rotation

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from evaluation.evaluate import EvaluationOptions, evaluate  # noqa: E402
from evaluation.evo_metrics import to_evo  # noqa: E402
from evaluation.reference import GnssEpochs  # noqa: E402
from slam.geometry.trajectory import QUALITIES, Trajectory  # noqa: E402


def hour_of_driving(
    seconds: float, rate: float, seed: int = 0
) -> tuple[Trajectory, Trajectory, GnssEpochs]:
    rng = np.random.default_rng(seed)
    t = 1.7e9 + np.arange(0, seconds, 1 / rate)
    s = 0.9 * (t - t[0])
    # back and forth along 130 m rows, 4.5 m apart
    lap = np.floor(s / 135.0)
    along = np.where(lap % 2 == 0, s % 135.0, 135.0 - s % 135.0)
    truth = np.c_[along, 4.5 * lap + 0.1 * np.sin(s / 3), 0.2 * np.sin(s / 40)]
    v = np.gradient(truth, t, axis=0)
    rot = Rotation.from_euler("z", np.arctan2(v[:, 1], v[:, 0])[:, None])
    drift = np.cumsum(rng.normal(0, 0.003, (len(t), 3)), axis=0)
    est = Trajectory(t + 0.02, truth + drift, rot, name="estimate")
    quality = np.full(len(t), QUALITIES.index("rtk_fixed"))
    quality[(s % 270) > 200] = QUALITIES.index("no_fix")  # outages at one end of every lap
    fixed = quality == QUALITIES.index("rtk_fixed")
    ref = Trajectory(
        t[fixed], truth[fixed] + rng.normal(0, 0.015, (fixed.sum(), 3)), None, quality[fixed], "RTK"
    )
    return est, ref, GnssEpochs(t, quality)


def evo_baseline(est: Trajectory, ref: Trajectory) -> float:
    from evo.core import metrics, sync

    t0 = time.perf_counter()
    r, e = sync.associate_trajectories(to_evo(ref), to_evo(est), max_diff=0.05)
    e = copy.deepcopy(e)
    e.align(r)
    ape = metrics.APE(metrics.PoseRelation.translation_part)
    ape.process_data((r, e))
    ape.get_all_statistics()
    return time.perf_counter() - t0


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__)
    parser.add_argument("--seconds", type=float, default=3600.0)
    parser.add_argument("--rate", type=float, default=10.0)
    parser.add_argument("--repeats", type=int, default=3)
    args = parser.parse_args()
    est, ref, gnss = hour_of_driving(args.seconds, args.rate)
    rows = []
    for label, options in (
        ("all metrics, se3", EvaluationOptions(align="se3", time_offset=0.0)),
        ("all metrics, start", EvaluationOptions(align="start", time_offset=0.0)),
        ("all metrics + offset estimate", EvaluationOptions(align="se3", time_offset=None)),
    ):
        times = []
        for _ in range(args.repeats):
            t0 = time.perf_counter()
            result = evaluate(est, ref, options, gnss)
            times.append(time.perf_counter() - t0)
        rows.append((label, min(times), result))
    baseline = min(evo_baseline(est, ref) for _ in range(args.repeats))
    print(
        f"{len(est)} estimate poses, {len(ref)} reference epochs ({args.seconds:.0f} s at {args.rate:g} Hz)"
    )
    print(
        f"{'run':32} {'time (s)':>9} {'vs evo APE':>11} {'mean err':>9} {'per-s total':>11} {'offset':>8}"
    )
    for label, seconds, result in rows:
        s = result.summary()
        print(
            f"{label:32} {seconds:9.3f} {seconds / baseline:10.2f}x {s['global_error']['mean']:9.3f} "
            f"{s['per_second']['total']:11.4f} {result.time_offset:8.4f}"
        )
    print(f"{'evo: associate + align + APE':32} {baseline:9.3f} {1.0:10.2f}x")
    ok = all(seconds < 2.0 for _, seconds, _ in rows)
    print(f"goal: all metrics under 2 s: {'met' if ok else 'NOT met'}")


if __name__ == "__main__":
    main()
