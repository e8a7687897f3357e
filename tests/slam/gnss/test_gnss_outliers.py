"""Garbage fixes are named, not mapped: impossible coordinates, and positions the vehicle cannot
have reached, judged against the majority of the fixes whatever fix comes first."""

from __future__ import annotations

import numpy as np
import pydantic
import pymap3d
import pytest

from slam.config import GnssConfig
from slam.gnss.fixes import select_fixes
from slam.gnss.gate import (
    IMPOSSIBLE,
    MAX_SPEED,
    SPEED_SIGMAS,
    UNREACHABLE,
    _majority,
    gate_fixes,
    impossible,
)
from tests.slam.gnss.test_gnss_selection import ORIGIN, SCANS, fix

MOWER = 5.0  # m/s: the tight gate a mower's config may set (the default suits a car too)


def drive(speed: float = 1.0, seconds: float = 10.0) -> tuple[np.ndarray, np.ndarray]:
    """Fixes at 10 Hz along a line east at `speed`: stamps and lat, lon, alt."""
    t = np.arange(0.0, seconds, 0.1)
    lat, lon, alt = pymap3d.enu2geodetic(speed * t, 0.0 * t, 0.0 * t, *ORIGIN)
    return t, np.c_[lat, lon, alt]


def moved(lla: np.ndarray, east: float, north: float = 0.0) -> np.ndarray:
    return np.array(pymap3d.enu2geodetic(east, north, 0.0, *lla))


def judge(
    t: np.ndarray, lla: np.ndarray, std: float = 0.03, max_speed: float = MOWER
) -> list[str | None]:
    return gate_fixes(t, lla, np.full(len(t), std), max_speed).reasons


def test_impossible_coordinates_are_named() -> None:
    lla = np.array(
        [
            [48.3, 11.6, 480.0],
            [91.0, 11.6, 480.0],
            [48.3, -180.5, 480.0],
            [0.0, 0.0, 0.0],  # null island: a receiver's default before its first fix
            [48.3, 11.6, 25_000.0],
            [48.3, 11.6, -6_000.0],
            [np.nan, 11.6, 480.0],
            [48.3, np.inf, 480.0],
            [0.0, 11.6, 5.0],  # the equator is a place
        ]
    )
    assert impossible(lla).tolist() == [False, True, True, True, True, True, True, True, False]


def test_a_latitude_91_fix_is_impossible_and_the_others_kept() -> None:
    t, lla = drive()
    lla[40, 0] = 91.0
    reasons = judge(t, lla)
    assert reasons[40] == IMPOSSIBLE
    assert reasons.count(None) == len(t) - 1


def test_a_fix_300_km_away_in_the_middle_is_unreachable() -> None:
    t, lla = drive()
    lla[50] = moved(lla[50], 300e3)
    reasons = judge(t, lla)
    assert reasons[50] == UNREACHABLE
    assert reasons.count(None) == len(t) - 1


def test_a_bad_first_fix_is_rejected_and_the_origin_is_the_next() -> None:
    t, lla = drive()
    lla[0] = moved(lla[0], 2e3, -800.0)
    gate = gate_fixes(t, lla, np.full(len(t), 0.03))
    assert gate.reasons[0] == UNREACHABLE and gate.reasons.count(None) == len(t) - 1
    assert gate.origin == 1


def test_a_run_of_bad_fixes_that_agree_among_themselves_is_rejected() -> None:
    """Five consecutive multipath fixes 40 m north, consistent with each other: each is
    reachable from the one before it, but not from the majority."""
    t, lla = drive()
    for k in range(30, 35):
        lla[k] = moved(lla[k], 0.0, 40.0)
    reasons = judge(t, lla)
    assert [reasons[k] for k in range(28, 37)] == [None, None, *[UNREACHABLE] * 5, None, None]
    assert reasons.count(None) == len(t) - 5


def test_a_bad_first_run_does_not_become_the_truth() -> None:
    """Three bad fixes first (a receiver still converging, 100 m off), then the drive."""
    t, lla = drive()
    for k in range(3):
        lla[k] = moved(lla[k], -100.0, 0.0)
    gate = gate_fixes(t, lla, np.full(len(t), 0.03))
    assert gate.reasons[:4] == [UNREACHABLE] * 3 + [None] and gate.origin == 3


def test_fast_but_possible_motion_is_kept() -> None:
    """4.5 m/s east, 20 s without fixes in which it covers 60 m, then 4.5 m/s north: all
    reachable at a mower's 5 m/s."""
    t, lla = drive(speed=4.5)
    north = np.array(pymap3d.enu2geodetic(4.5 * t[-1] + 60.0, 4.5 * t, 0.0 * t, *ORIGIN)).T
    assert judge(np.r_[t, t + t[-1] + 20.0], np.r_[lla, north]) == [None] * (2 * len(t))


def test_noisy_fixes_get_their_std_as_slack() -> None:
    """Single fixes with 1 m std jump by metres between epochs at walking speed: kept."""
    t, lla = drive(speed=0.5)
    rng = np.random.default_rng(0)
    noisy = np.array([moved(p, *rng.normal(0.0, 1.0, 2)) for p in lla])
    assert judge(t, noisy, std=1.7) == [None] * len(t)
    assert judge(t, noisy, std=0.03).count(UNREACHABLE) > 10  # as RTK they would not agree


def test_the_mapper_counts_each_rejection_by_reason_and_keeps_a_true_origin() -> None:
    fixes = [fix(t, t) for t in np.arange(0.1, 9.9, 0.1)]
    first = fix(0.1, 0.0)
    first.latitude = 91.0
    fixes[0] = first
    fixes[1] = fix(0.2, 250e3, 120e3)  # the first fix with valid coordinates: 277 km off
    fixes[50].latitude, fixes[50].longitude = 0.0, 0.0
    for k in range(70, 73):
        fixes[k] = fix(fixes[k].stamp, fixes[k].stamp, 30.0)
    sel = select_fixes(fixes, SCANS, GnssConfig())
    assert sel.reasons[IMPOSSIBLE] == 2 and sel.reasons[UNREACHABLE] == 4
    assert sel.reasons["used"] == len(sel.measurements) == len(fixes) - 6
    true_origin = pymap3d.enu2geodetic(0.3, 0.0, 0.0, *ORIGIN)
    assert sel.origin == pytest.approx(true_origin, abs=1e-9)
    enu = np.array([m.enu for m in sel.measurements])
    assert np.abs(enu[:, 1]).max() < 1e-3 and enu[:, 0].max() < 10.0  # on the line east
    assert sel.summary()["by_reason"][UNREACHABLE] == 4


def test_a_configured_origin_must_be_on_earth() -> None:
    with pytest.raises(pydantic.ValidationError, match="less than or equal to 90"):
        GnssConfig(origin=(91.0, 11.6, 480.0))


def test_the_default_gate_keeps_a_car_and_rejects_what_no_car_reaches() -> None:
    """KITTI's car at 20 m/s keeps every fix by default; a jump of 1 km in 0.1 s does not."""
    t, lla = drive(speed=20.0)
    assert judge(t, lla, max_speed=MAX_SPEED) == [None] * len(t)
    lla[40] = moved(lla[40], 1000.0)
    assert judge(t, lla, max_speed=MAX_SPEED)[40] == UNREACHABLE


@pytest.mark.parametrize("outage_at", [35, 30])
def test_a_bad_run_beside_an_outage_is_rejected_and_the_drive_kept(outage_at: int) -> None:
    """Five multipath fixes 40 m north, with 10 s without fixes right after them (35) or right
    before them (30): across the outage the bad run is reachable from the good fixes on the
    other side. The chain takes the longer predecessor (the majority), not the latest run, and
    both stretches of the drive are kept."""
    t, lla = drive()
    t = np.r_[t[:outage_at], t[outage_at:] + 10.0]
    lla = np.array(pymap3d.enu2geodetic(t, 0.0 * t, 0.0 * t, *ORIGIN)).T
    for k in range(30, 35):
        lla[k] = moved(lla[k], 0.0, 40.0)
    reasons = judge(t, lla)
    assert [k for k, why in enumerate(reasons) if why is not None] == list(range(30, 35))
    assert {reasons[k] for k in range(30, 35)} == {UNREACHABLE}


def quadratic_majority(
    stamps: np.ndarray, pos: np.ndarray, std: np.ndarray, max_speed: float, sigmas: float
) -> np.ndarray:
    """The gate's chain the straightforward way: every earlier run tested against each run."""

    def reachable(i: int, j: int) -> bool:
        distance = np.linalg.norm(pos[j] - pos[i])
        return distance <= max_speed * (stamps[j] - stamps[i]) + sigmas * np.hypot(std[i], std[j])

    n = len(stamps)
    step = np.diff(stamps)
    moving = step[step > 0]
    usual = np.median(moving) if moving.size else np.inf
    starts = [0] + [k + 1 for k in range(n - 1) if not reachable(k, k + 1) or step[k] > 3 * usual]
    ends = [*(s - 1 for s in starts[1:]), n - 1]
    best = [e - s + 1 for s, e in zip(starts, ends, strict=True)]
    before = [-1] * len(starts)
    for s in range(1, len(starts)):
        chain = [-1, 0]  # the predecessor and its best; the earliest wins a tie
        for r in range(s):
            if reachable(ends[r], starts[s]) and best[r] > chain[1]:
                chain = [r, best[r]]
        if chain[0] >= 0:
            before[s], best[s] = chain[0], best[s] + chain[1]
    kept = np.zeros(n, dtype=bool)
    s = int(np.argmax(best))
    while s >= 0:
        kept[starts[s] : ends[s] + 1] = True
        s = before[s]
    return kept


def noisy_fixes(
    seed: int, n: int = 1000, jitter: float = 3.0, rate: float = 10.0, wild: float = 100.0
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Stamps, ENU positions and stds of laps at a few m/s with metre jitter under a claimed std
    of centimetres, multipath runs, jumps and outages: most fixes are runs of their own, and the
    bag lasts long against the fixes' spread over the speed limit (most earlier runs are old)."""
    rng = np.random.default_rng(seed)
    t = np.arange(n) / rate + 1.7e9  # epoch-sized stamps, as in a bag
    for at in rng.choice(n, 4, replace=False):
        t[at:] += rng.uniform(2.0, 30.0)  # outages
    radius, speed = rng.uniform(5.0, 30.0), rng.uniform(1.0, 4.0)  # laps of a small park
    heading = speed * (t - t[0]) / radius
    path = radius * np.c_[np.cos(heading), np.sin(heading), 0.0 * t]
    pos = path + rng.normal(0.0, jitter, (n, 3)) * [1.0, 1.0, 0.3]
    for at in rng.choice(n - 10, 6, replace=False):
        pos[at : at + rng.integers(1, 10)] += rng.normal(0.0, 30.0, 3)  # multipath runs
    pos[rng.choice(n, 2, replace=False)] += rng.normal(0.0, wild, (2, 3))  # jumps
    std = np.where(rng.random(n) < 0.8, 0.03, rng.uniform(0.03, 2.0, n))
    return t, pos, std


@pytest.mark.parametrize("seed", range(8))
@pytest.mark.parametrize("max_speed", [MOWER, MAX_SPEED])
def test_the_linear_chain_is_the_quadratic_one(seed: int, max_speed: float) -> None:
    """Old runs are taken as reachable without testing them: the same chain as testing every
    earlier run, on jittery fixes with outliers and outages (ties included: whole numbers)."""
    t, pos, std = noisy_fixes(seed, jitter=[0.3, 3.0][seed % 2])
    kept = _majority(t, pos, std, max_speed, SPEED_SIGMAS)
    assert kept.tolist() == quadratic_majority(t, pos, std, max_speed, SPEED_SIGMAS).tolist()


def test_a_tie_between_an_old_and_a_recent_run_goes_to_the_earlier() -> None:
    """Run 3 is reachable from run 0 (old: it ended more than the fixes' spread over the speed
    limit before) and from run 1 (recent), both chains of one fix: np.argmax's tie-breaking, the
    earlier run, as when every earlier run was tested. Run 2 is not reachable from run 3's
    start; run 3's second fix makes it the longest chain."""
    t = np.array([0.0, 55.0, 109.9, 110.0, 110.1])
    pos = np.c_[[0.0, 100.0, 0.0, 50.0, 50.0], np.zeros((5, 2))]
    kept = _majority(t, pos, np.zeros(5), 1.0, SPEED_SIGMAS)
    assert kept.tolist() == [True, False, False, True, True]
    assert kept.tolist() == quadratic_majority(t, pos, np.zeros(5), 1.0, SPEED_SIGMAS).tolist()
