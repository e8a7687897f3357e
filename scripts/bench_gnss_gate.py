"""The GNSS gate's time on an hour of noisy fixes, against the quadratic chain it replaced.

Fixes at 10 Hz with 3 m of jitter under a claimed std of 3 cm (a receiver that overstates its
accuracy) are almost each a run of their own, so the runs are as many as the fixes. The gate used
to test each run against every earlier one (4.9 s on 36k fixes); now only the runs that ended
less than the fixes' spread over the speed limit before, the older ones being reachable anyway.

    .venv/bin/python scripts/bench_gnss_gate.py                     # a mower's laps in a park
    .venv/bin/python scripts/bench_gnss_gate.py --drive street      # a car's 30 km
    .venv/bin/python scripts/bench_gnss_gate.py --reference 36000   # the quadratic one on all

The quadratic reference runs on the first `--reference` fixes (it is slow), the new gate on the
same ones and on all of them; both must keep the same fixes.
"""

from __future__ import annotations

import argparse
import time

import numpy as np
import pymap3d

from slam.gnss.gate import (
    MAX_SPEED,
    SPEED_SIGMAS,
    _majority,
    _positions,
    chain_fixes,
    gate_fixes,
    reachable,
    runs,
)

ORIGIN = (48.3, 11.6, 480.0)
RATE = 10.0  # Hz
JITTER = 3.0  # m, per axis horizontally
CLAIMED = 0.03  # m: the std the receiver reports


def fixes(n: int, drive: str, seed: int) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Stamps, lat/lon/alt and claimed std of `n` fixes with a few outages and multipath runs."""
    rng = np.random.default_rng(seed)
    t = 1.7e9 + np.arange(n) / RATE
    for at in rng.choice(n, 5, replace=False):
        t[at:] += rng.uniform(5.0, 60.0)  # outages: a bridge, a tree line
    if drive == "park":  # laps of 60 m radius at 1.5 m/s
        angle = 1.5 * (t - t[0]) / 60.0
        east, north = 60.0 * np.cos(angle), 60.0 * np.sin(angle)
    else:  # a winding street at 10 m/s
        heading = np.cumsum(rng.normal(0.0, 0.01, n))
        east, north = np.cumsum(10.0 / RATE * np.c_[np.cos(heading), np.sin(heading)], axis=0).T
    east = east + rng.normal(0.0, JITTER, n)
    north = north + rng.normal(0.0, JITTER, n)
    up = rng.normal(0.0, JITTER / 2, n)
    for at in rng.choice(n - 20, 20, replace=False):
        east[at : at + 20] += rng.normal(0.0, 40.0)  # multipath
    lat, lon, alt = pymap3d.enu2geodetic(east, north, up, *ORIGIN)
    return t, np.c_[lat, lon, alt], np.full(n, CLAIMED)


def quadratic_majority(
    stamps: np.ndarray, pos: np.ndarray, std: np.ndarray, max_speed: float, sigmas: float
) -> np.ndarray:
    """The gate's chain the plain way: each run tested against every earlier one."""
    starts, ends = runs(stamps, pos, std, max_speed, sigmas)
    best = ends - starts + 1
    before = np.full(len(starts), -1)
    for s in range(1, len(starts)):
        earlier = np.arange(s)
        heads = np.full(s, starts[s])
        joins = np.flatnonzero(reachable(stamps, pos, std, max_speed, sigmas, ends[earlier], heads))
        if joins.size:
            r = joins[np.argmax(best[joins])]
            before[s], best[s] = r, best[s] + best[r]
    return chain_fixes(len(stamps), starts, ends, best, before)


def timed(function, *args) -> tuple[float, object]:
    start = time.perf_counter()
    result = function(*args)
    return time.perf_counter() - start, result


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--fixes", type=int, default=36_000)
    parser.add_argument("--reference", type=int, default=6_000, help="fixes for the quadratic")
    parser.add_argument("--drive", choices=["park", "street"], default="park")
    parser.add_argument("--seed", type=int, default=0)
    args = parser.parse_args()

    t, lla, std = fixes(args.fixes, args.drive, args.seed)
    seconds, gate = timed(gate_fixes, t, lla, std)
    kept = sum(reason is None for reason in gate.reasons)
    pos = _positions(lla)
    step = np.diff(t)
    runs = 1 + int(np.sum(np.linalg.norm(np.diff(pos, axis=0), axis=1) > MAX_SPEED * step + 0.13))
    print(
        f"{args.drive}: {args.fixes} fixes, ~{runs} runs, {kept} kept: gate_fixes {seconds:.2f} s"
    )

    m = min(args.reference, args.fixes)
    small = _positions(lla[:m])
    linear, new = timed(_majority, t[:m], small, std[:m], MAX_SPEED, SPEED_SIGMAS)
    quadratic, old = timed(quadratic_majority, t[:m], small, std[:m], MAX_SPEED, SPEED_SIGMAS)
    assert np.array_equal(new, old), "the gates keep different fixes"
    print(
        f"first {m} fixes: quadratic {quadratic:.2f} s, linear {linear:.3f} s, "
        f"ratio {quadratic / linear:.0f}x (same fixes kept)"
    )
    if m < args.fixes:
        print(
            f"quadratic extrapolated to {args.fixes} fixes: ~{quadratic * (args.fixes / m) ** 2:.1f}"
            f" s, {quadratic * (args.fixes / m) ** 2 / seconds:.0f}x the gate's {seconds:.2f} s"
        )


if __name__ == "__main__":
    main()
