"""`--estimate-offset` where the drive shows the offset, and a refusal where it cannot: after an
alignment, a shift on a straight drive at constant speed is only a translation."""

from __future__ import annotations

import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from evaluation.evaluate import EvaluationOptions, evaluate
from evaluation.time_offset import MAX_STD, estimate_time_offset
from slam.geometry.trajectory import Trajectory

TRUE_OFFSET = -0.10  # s to add to the estimate's stamps


def drive(speed: np.ndarray, yaw_rate: np.ndarray, rate: float = 10.0) -> Trajectory:
    """A planar drive from its speed and yaw rate per epoch."""
    t = 200.0 + np.arange(len(speed)) / rate
    yaw = np.cumsum(yaw_rate) / rate
    step = np.c_[np.cos(yaw), np.sin(yaw), np.zeros_like(yaw)] * speed[:, None] / rate
    return Trajectory(
        t, np.cumsum(step, axis=0), Rotation.from_euler("z", yaw[:, None]), name="drive"
    )


def pair(truth: Trajectory, seed: int = 3) -> tuple[Trajectory, Trajectory]:
    """A reference with 2 cm GNSS noise, and a smooth estimate whose clock runs 0.1 s behind."""
    rng = np.random.default_rng(seed)
    ref = Trajectory(truth.stamps, truth.positions + rng.normal(0, 0.02, truth.positions.shape))
    est = truth.shifted(-TRUE_OFFSET)
    return est, ref


def row(seconds: float = 60.0) -> Trajectory:
    n = int(seconds * 10)
    return drive(np.full(n, 1.0), np.zeros(n))


def test_a_straight_row_at_constant_speed_is_refused_after_alignment() -> None:
    est, ref = pair(row())
    for mode in ("4dof", "se3", "start"):
        found = estimate_time_offset(est, ref, mode)
        assert found.offset == 0.0 and found.std > MAX_STD, (mode, found)
        assert "cannot tell" in found.refused
    result = evaluate(est, ref, EvaluationOptions(align="4dof", time_offset=None))
    assert result.time_offset == 0.0  # left unshifted, and said in one line
    assert [n for n in result.notes if n.startswith("time offset not estimated")]
    assert result.summary()["time_offset_estimate"]["refused"]


def test_without_alignment_a_straight_row_shows_the_offset() -> None:
    est, ref = pair(row())
    found = estimate_time_offset(est, ref, "none")
    assert found.refused is None and found.offset == pytest.approx(TRUE_OFFSET, abs=0.01)
    assert found.std < 0.01


def test_turns_and_speed_changes_show_the_offset_after_alignment() -> None:
    n = 600
    s = np.arange(n) / 10.0
    speed = 1.0 + 0.5 * np.sin(0.3 * s)  # speeding up and slowing down
    yaw_rate = np.where((s > 25) & (s < 35), np.pi / 10, 0.0)  # a headland U-turn
    est, ref = pair(drive(speed, yaw_rate))
    moved = est.transformed(Rotation.from_euler("z", 0.4), np.array([3.0, -2.0, 0.5]))
    for mode in ("4dof", "se3"):
        found = estimate_time_offset(moved, ref, mode)
        assert found.refused is None, (mode, found)
        assert found.offset == pytest.approx(TRUE_OFFSET, abs=0.01) and found.std < 0.01


def test_se3_on_an_exactly_straight_drive_aligns_what_it_can() -> None:
    """evo's Umeyama refuses a line ("Degenerate covariance rank"); the rotation about the line
    is left at zero, and the report says so."""
    ref = row(20.0)
    est = ref.transformed(Rotation.from_euler("z", 0.5), np.array([4.0, 1.0, 0.2]))
    result = evaluate(est, ref, EvaluationOptions(align="se3"))
    assert result.summary()["global_error"]["max"] < 1e-9
    assert result.ape["rmse"] < 1e-9
    rotation, _ = result.to_reference
    np.testing.assert_allclose(rotation.as_rotvec(), [0, 0, -0.5], atol=1e-9)
    assert any("rotation about its line is free" in n for n in result.notes)


def test_an_offset_between_the_grid_steps_is_found_by_the_parabola() -> None:
    """The fine grid steps 5 ms; 102.3 ms lies between its points, and the parabola through
    the best three finds it to a millisecond (the grid alone stops 2.3 ms short)."""
    truth = row()
    rng = np.random.default_rng(3)
    ref = Trajectory(truth.stamps, truth.positions + rng.normal(0, 0.02, truth.positions.shape))
    found = estimate_time_offset(truth.shifted(0.1023), ref, "none")
    assert found.refused is None
    assert found.offset == pytest.approx(-0.1023, abs=0.001)


def test_the_uncertainty_grows_with_the_reference_noise() -> None:
    """The 1-sigma is the residual over the root of the information: ten times the GNSS
    noise, ten times the 1-sigma (both noises above the 1 cm floor)."""
    truth = row()
    stds = []
    for noise in (0.02, 0.2):
        rng = np.random.default_rng(3)
        ref = Trajectory(
            truth.stamps, truth.positions + rng.normal(0, noise, truth.positions.shape)
        )
        stds.append(estimate_time_offset(truth.shifted(-TRUE_OFFSET), ref, "none").std)
    assert stds[1] / stds[0] == pytest.approx(10.0, rel=0.1)


def test_an_offset_at_the_edge_of_the_search_is_refused() -> None:
    """A clock 1.5 s off, searched over ±1 s: the best is at the edge, not the offset, so the
    estimate is left unshifted and says why."""
    truth = row()
    found = estimate_time_offset(truth.shifted(1.5), truth, "none", search=1.0)
    assert found.offset == 0.0 and "edge" in found.refused
