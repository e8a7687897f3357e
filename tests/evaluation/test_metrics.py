"""Exact cases whose answers are computed by hand."""

from __future__ import annotations

import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from evaluation.association import associate, interpolate
from evaluation.evaluate import EvaluationOptions, evaluate
from evaluation.segments import split_errors, time_since_good
from evaluation.time_offset import estimate_time_offset
from slam.geometry.trajectory import Trajectory


def straight(duration: float = 20.0, rate: float = 10.0, speed: float = 1.0) -> Trajectory:
    t = 1000.0 + np.arange(0, duration + 1e-9, 1 / rate)
    p = np.c_[speed * (t - t[0]), np.zeros_like(t), np.zeros_like(t)]
    return Trajectory(t, p, Rotation.identity(len(t)), name="ref")


def curvy(duration: float = 60.0, rate: float = 10.0) -> Trajectory:
    t = 500.0 + np.arange(0, duration + 1e-9, 1 / rate)
    s = t - t[0]
    p = np.c_[5 * np.sin(0.2 * s) + s, 4 * np.sin(0.13 * s), 0.3 * np.sin(0.5 * s)]
    v = np.gradient(p, t, axis=0)
    return Trajectory(
        t, p, Rotation.from_euler("z", np.arctan2(v[:, 1], v[:, 0])[:, None]), name="ref"
    )


def run(est: Trajectory, ref: Trajectory, **kw):
    return evaluate(est, ref, EvaluationOptions(**kw))


def test_self_is_zero() -> None:
    ref = curvy()
    for mode in ("none", "start", "se3", "4dof"):
        r = run(ref, ref, align=mode)
        s = r.summary()
        assert s["global_error"]["max"] == pytest.approx(0, abs=1e-9)
        assert s["per_second"]["total"] == pytest.approx(0, abs=1e-9)
        assert s["ape"]["rmse"] == pytest.approx(0, abs=1e-9)
        assert s["rpe"]["rmse"] == pytest.approx(0, abs=1e-9)


def test_constant_offset() -> None:
    ref = straight()
    est = ref.transformed(Rotation.identity(), np.array([0.3, 0.4, 0.0]))
    s = run(est, ref, align="none").summary()
    assert s["global_error"]["mean"] == pytest.approx(0.5) and s["global_error"][
        "final"
    ] == pytest.approx(0.5)
    assert s["per_second"]["total"] == pytest.approx(0, abs=1e-12)  # a constant offset cancels
    assert run(est, ref, align="start").summary()["global_error"]["max"] == pytest.approx(
        0, abs=1e-12
    )


def test_known_drift_rate() -> None:
    ref = straight(duration=20.0)
    drift = 0.02  # m/s across track (+y)
    est = Trajectory(
        ref.stamps,
        ref.positions
        + np.c_[np.zeros(len(ref)), drift * (ref.stamps - ref.stamps[0]), np.zeros(len(ref))],
        ref.orientations,
        name="est",
    )
    s = run(est, ref, align="none").summary()
    assert s["global_error"]["final"] == pytest.approx(drift * 20)
    assert s["global_error"]["mean"] == pytest.approx(drift * 10)
    ps = s["per_second"]
    assert ps["cross"] == pytest.approx(drift) and ps["along"] == pytest.approx(0, abs=1e-12)
    assert ps["pairs"] == len(ref) - 10  # every epoch with one a second later
    assert run(est, ref, align="none", delta=2.0).summary()["per_second"]["cross"] == pytest.approx(
        2 * drift
    )


def test_known_time_shift() -> None:
    ref = straight(speed=1.5)
    late = ref.shifted(0.1)  # the estimate's clock runs 0.1 s behind
    s = run(late, ref, align="none").summary()
    assert s["global_error"]["median"] == pytest.approx(
        0.15, abs=1e-9
    )  # speed × shift, along track
    fixed = run(late, ref, align="none", time_offset=-0.1).summary()
    assert fixed["global_error"]["max"] == pytest.approx(0, abs=1e-9)


def test_offset_estimator_recovers_a_tenth_of_a_second() -> None:
    ref = curvy()
    est = ref.shifted(0.1).transformed(Rotation.from_euler("z", 0.3), np.array([5.0, -2.0, 0.1]))
    found = estimate_time_offset(est, ref)
    assert found.offset == pytest.approx(-0.1, abs=0.005) and found.refused is None
    r = run(est, ref, align="4dof", time_offset=None)
    assert (
        r.time_offset == pytest.approx(-0.1, abs=0.005)
        and r.summary()["global_error"]["max"] < 0.02
    )


def test_interpolation_respects_gaps() -> None:
    traj = Trajectory(np.array([0.0, 1.0, 5.0]), np.array([[0, 0, 0], [1, 0, 0], [5, 0, 0]]))
    at, valid = interpolate(traj, np.array([0.5, 1.0, 3.0, 5.0, 6.0]), max_gap=1.5)
    assert valid.tolist() == [True, True, False, True, False]
    np.testing.assert_allclose(at.positions[:, 0], [0.5, 1.0, 5.0])
    with pytest.raises(ValueError, match="fewer than 2 epochs"):
        associate(traj.shifted(100), traj)


def test_alignment_modes_recover_a_rigid_motion() -> None:
    ref = curvy()
    moved = ref.transformed(
        Rotation.from_euler("zyx", [0.7, 0.02, -0.03]), np.array([10.0, 3.0, -1.0])
    )
    for mode in ("start", "se3"):
        assert run(moved, ref, align=mode).summary()["global_error"]["max"] < 1e-6
    yaw_only = ref.transformed(Rotation.from_euler("z", -1.1), np.array([1.0, 2.0, 3.0]))
    assert run(yaw_only, ref, align="4dof").summary()["global_error"]["max"] < 1e-6
    assert (
        run(moved, ref, align="4dof").summary()["global_error"]["3d"]["max"] > 0.1
    )  # roll/pitch stay


def test_segments_split_by_outage_and_time_since_loss() -> None:
    stamps = np.arange(0.0, 60.0, 0.1)
    good = stamps[(stamps < 10) | (stamps >= 40)]
    since = time_since_good(stamps, good)
    error = np.where(since < 1e9, 0.01 * since, 0.0)
    seg = split_errors(stamps, error, good, None, threshold=1.0)
    assert seg["outages"] == 1 and seg["longest_outage_s"] == pytest.approx(28.9, abs=0.11)
    assert seg["covered"]["max"] <= 0.01 + 1e-12 and seg["outage"]["max"] == pytest.approx(
        0.3, abs=0.002
    )
    assert abs(seg["since_loss"]["count"][0] - (100 + 200 + 50)) <= 2  # before, after, outage start
    # 20-40 s bin: the outage's last 10 s, 20.1 to 30 s after the last fix at 9.9 s
    assert seg["since_loss"]["mean"][3] == pytest.approx(0.01 * 25.05, abs=0.002)
