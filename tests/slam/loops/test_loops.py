"""Loop closure on a synthetic solar park: a true revisit is accepted precisely; a registration that
lands one row over is rejected by the gate with a tight uncertainty and as ambiguous with a loose
one, unless a unique feature is in view; candidates respect the gaps, the gate and the cap; the
closure factor is exact at its measurement and robust far from it."""

from __future__ import annotations

import json

import gtsam
import numpy as np
import pytest
from gtsam.symbol_shorthand import X
from scipy.spatial.transform import Rotation

from slam.config.loops import LoopAdvanced
from slam.config.odometry import OdometryAdvanced
from slam.graph.submaps import Submap
from slam.loops import search as search_module
from slam.loops import target_pieces, verification
from slam.loops.candidates import candidate_pairs
from slam.loops.closure import LoopClosure, LoopRejection
from slam.loops.factor import closure_factor, closure_information, closure_noise
from slam.loops.search import LoopSearch, search_loops
from slam.loops.verification import LoopTarget, _refined, verify

SPACING = 4.5  # m between row centres (along x); rows run along y
POLE_PITCH = 4.0
TILT = np.radians(25.0)
ROWS = 30
LENGTH = 120.0  # m of row, from y = 0
RADIUS = 25.0  # m: what a scan sees
DENSITY = 20.0  # points per square metre of surface

# The park's side: a fence along the first row and an inverter station by it, unique in view.
FENCE_X = -4.0
STATION = ((-10.0, 20.0, 0.0), (4.0, 8.0, 3.0))  # corner and size


def _box(corner, size, rng: np.random.Generator) -> np.ndarray:
    faces = []
    for axis in range(3):
        others = [d for d in range(3) if d != axis]
        n = int(size[others[0]] * size[others[1]] * DENSITY)
        for side in (0, 1):
            face = np.empty((n, 3))
            face[:, axis] = corner[axis] + side * size[axis]
            for d in others:
                face[:, d] = corner[d] + rng.uniform(0, size[d], n)
            faces.append(face)
    return np.concatenate(faces)


def park(
    centre, rng: np.random.Generator, feature: bool = False, panels: bool = True
) -> np.ndarray:
    """World points within RADIUS of `centre` (x, y): noisy flat ground, tilted panels 2 m wide at
    1.5 m, poles every 4 m; with `feature` the fence and the station; without `panels` a different
    place altogether (ground and a few sheds)."""
    cx, cy = centre
    parts = []
    n = int(np.pi * RADIUS**2 * DENSITY)
    r, a = RADIUS * np.sqrt(rng.uniform(0, 1, n)), rng.uniform(0, 2 * np.pi, n)
    parts.append(np.c_[cx + r * np.cos(a), cy + r * np.sin(a), rng.normal(0, 0.02, n)])
    y_lo, y_hi = max(0.0, cy - RADIUS), min(LENGTH, cy + RADIUS)
    for k in range(ROWS if panels and y_hi > y_lo else 0):
        x0 = k * SPACING
        if abs(x0 - cx) > RADIUS + 1:
            continue
        m = int(2.0 * (y_hi - y_lo) * DENSITY)
        u, y = rng.uniform(-1, 1, m), rng.uniform(y_lo, y_hi, m)
        z = 1.5 + u * np.sin(TILT) + rng.normal(0, 0.01, m)
        parts.append(np.c_[x0 + u * np.cos(TILT), y, z])
        for yp in np.arange(2.0, LENGTH, POLE_PITCH):
            if y_lo <= yp <= y_hi:
                h, t = rng.uniform(0, 1.4, 60), rng.uniform(0, 2 * np.pi, 60)
                parts.append(np.c_[x0 + 0.05 * np.cos(t), yp + 0.05 * np.sin(t), h])
    if feature:
        m = int(LENGTH * 2.0 * DENSITY)
        parts.append(
            np.c_[rng.normal(FENCE_X, 0.01, m), rng.uniform(0, LENGTH, m), rng.uniform(0, 2, m)]
        )
        parts.append(_box(*STATION, rng))
    if not panels:
        for _ in range(6):
            corner = (cx + rng.uniform(-20, 15), cy + rng.uniform(-20, 15), 0.0)
            parts.append(_box(corner, rng.uniform(2, 6, 3), rng))
    world = np.concatenate(parts)
    return world[np.hypot(world[:, 0] - cx, world[:, 1] - cy) <= RADIUS]


def pose(x: float, y: float, yaw_deg: float = 0.0, z: float = 1.8) -> np.ndarray:
    out = np.eye(4)
    out[:3, :3] = Rotation.from_euler("z", yaw_deg, degrees=True).as_matrix()
    out[:3, 3] = (x, y, z)
    return out


def scan(sensor: np.ndarray, rng: np.random.Generator, **kw) -> np.ndarray:
    """The park around `sensor` in the sensor's frame (a fresh sample: no shared points)."""
    return (park(sensor[:2, 3], rng, **kw) - sensor[:3, 3]) @ sensor[:3, :3]


def covariance(sigma_translation: float, sigma_rotation: float = 0.05) -> np.ndarray:
    return np.diag([sigma_rotation**2] * 3 + [sigma_translation**2] * 3)


def errors(a: np.ndarray, b: np.ndarray) -> tuple[float, float]:
    """Translation (m) and rotation (deg) between two poses."""
    d = np.linalg.solve(a, b)
    return float(np.linalg.norm(d[:3, 3])), float(
        np.degrees(Rotation.from_matrix(d[:3, :3]).magnitude())
    )


# A revisit of the corridor between rows 10 and 11, driven the other way: nothing but rows in view.
MIDDLE_A, MIDDLE_B = pose(47.25, 50.0, 90.0), pose(47.5, 55.0, -90.0)
# A revisit of the corridor by the first row: the fence and the station in view.
SIDE_A, SIDE_B = pose(2.25, 20.0, 90.0), pose(2.5, 25.0, -90.0)


@pytest.fixture(scope="module")
def middle() -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    rng = np.random.default_rng(1)
    return scan(MIDDLE_A, rng), scan(MIDDLE_B, rng), np.linalg.solve(MIDDLE_A, MIDDLE_B)


def test_true_revisit_is_accepted_precisely(middle) -> None:
    target, query, truth = middle
    estimate = truth @ pose(0.3, 0.2, 2.0, z=0.0)  # 0.36 m and 2 degrees off
    result = verify(
        target, query, estimate, covariance(0.3), LoopAdvanced(), OdometryAdvanced(), i=3, j=40
    )
    assert isinstance(result, LoopClosure), result
    assert (result.i, result.j) == (3, 40)
    translation, rotation = errors(truth, result.relative)
    assert translation < 0.05 and rotation < 0.5
    assert result.fitness > 0.8 and result.overlap > 0.8 and result.rmse < 0.05
    assert result.shift == pytest.approx(0.36, abs=0.05)


def test_snapping_one_row_over_is_beyond_a_tight_uncertainty(middle) -> None:
    target, query, truth = middle
    # 2.7 m across the rows (j's y axis is the world's x): ICP snaps to the row 4.5 m from the
    # truth, 1.8 m from the estimate, which is 6 sigmas of a 0.3 m uncertainty.
    estimate = truth @ pose(0.0, 2.7, 0.0, z=0.0)
    result = verify(target, query, estimate, covariance(0.3), LoopAdvanced(), OdometryAdvanced())
    assert isinstance(result, LoopRejection), result
    assert result.reason == "beyond uncertainty"
    assert result.fitness > 0.8  # an excellent fit: only the gate can tell
    assert errors(truth, result.relative)[0] == pytest.approx(SPACING, abs=0.2)
    assert result.shift == pytest.approx(1.8, abs=0.2)
    assert result.mahalanobis > 4.0


def test_loose_uncertainty_among_identical_rows_is_ambiguous(middle) -> None:
    target, query, truth = middle
    estimate = truth @ pose(0.3, 0.2, 2.0, z=0.0)
    result = verify(target, query, estimate, covariance(3.0), LoopAdvanced(), OdometryAdvanced())
    assert isinstance(result, LoopRejection), result
    assert result.reason == "ambiguous (aliasing)"
    assert result.rival_fitness >= 0.9 * result.fitness
    assert result.rival_shift > 1.0


def test_loose_uncertainty_with_a_unique_feature_is_accepted_at_the_right_row() -> None:
    rng = np.random.default_rng(2)
    target, query = scan(SIDE_A, rng, feature=True), scan(SIDE_B, rng, feature=True)
    truth = np.linalg.solve(SIDE_A, SIDE_B)
    estimate = truth @ pose(0.3, 0.2, 2.0, z=0.0)
    result = verify(target, query, estimate, covariance(3.0), LoopAdvanced(), OdometryAdvanced())
    assert isinstance(result, LoopClosure), result
    translation, rotation = errors(truth, result.relative)
    assert translation < 0.1 and rotation < 0.5


def test_no_overlap_and_a_different_place_are_rejected(middle) -> None:
    target, query, truth = middle
    far = verify(
        target,
        query,
        truth @ pose(0.0, 60.0, 0.0, z=0.0),
        covariance(0.3),
        LoopAdvanced(),
        OdometryAdvanced(),
    )
    assert isinstance(far, LoopRejection) and far.reason == "no overlap"
    # Sheds on open ground, placed where the park is: the ground fits, nothing else does.
    elsewhere = scan(MIDDLE_B, np.random.default_rng(3), panels=False)
    wrong = verify(target, elsewhere, truth, covariance(0.3), LoopAdvanced(), OdometryAdvanced())
    assert isinstance(wrong, LoopRejection) and wrong.reason == "low fitness"
    assert wrong.overlap > 0.3 and wrong.fitness < 0.6


def test_candidates_respect_gaps_gate_and_cap() -> None:
    """Six submaps 20 m and 20 s apart; node 5 has come back near the start."""
    submaps = [Submap(k, k, np.zeros((1, 3)), None) for k in range(6)]
    xy = [(0, 0), (6, 0), (14, 0), (40, 0), (3, 0), (2, 0)]  # from node 5: 2, 4, 12, 38, 1 m
    poses = np.stack([pose(x, y) for x, y in xy])
    travelled = 20.0 * np.arange(6)
    stamps = travelled.copy()
    sigma: dict[tuple[int, int], float] = {}
    asked = []

    def relative(i: int, j: int) -> np.ndarray:
        asked.append((i, j))
        return covariance(sigma.get((i, j), 0.5))

    def of_5(config: LoopAdvanced, travelled=travelled, stamps=stamps) -> list[tuple[int, int]]:
        pairs = candidate_pairs(submaps, poses, travelled, stamps, relative, config)
        return [(i, j) for i, j, _ in pairs if j == 5]

    # 12 m > 8 m + 3 x 0.5 m and 38 m are out of the gate; node 4 is 20 m / 20 s back only.
    assert of_5(LoopAdvanced()) == [(0, 5), (1, 5)]
    assert (4, 5) not in asked  # the covariance is asked for pairs past both gaps only
    sigma[(2, 5)] = 2.0  # 12 m < 8 m + 3 x 2 m: in the gate, after the nearer two
    assert of_5(LoopAdvanced(max_candidates=2)) == [(0, 5), (1, 5)]
    assert of_5(LoopAdvanced(max_candidates=3)) == [(0, 5), (1, 5), (2, 5)]
    assert of_5(LoopAdvanced(max_candidates=1)) == [(0, 5)]

    wide = LoopAdvanced(max_candidates=6)
    later, farther = stamps.copy(), travelled.copy()
    later[5] += 100.0  # a long pause: the time gap alone is met
    assert (4, 5) not in of_5(wide, stamps=later)
    farther[5] += 100.0  # a fast detour: the distance gap alone is met
    assert (4, 5) not in of_5(wide, travelled=farther)
    assert of_5(wide, travelled=farther, stamps=later)[0] == (4, 5)  # both: the nearest


def test_search_loops_closes_a_return_pass_against_its_own_truth() -> None:
    """Out and back along the corridor by the first row; the return's estimate has drifted."""
    rng = np.random.default_rng(4)
    truth = [pose(2.25, y, 90.0) for y in (10.0, 25.0, 40.0)]
    truth += [pose(2.5, y, -90.0) for y in (40.5, 25.5, 10.5)]
    travelled = np.array([0.0, 15.0, 30.0, 70.0, 85.0, 100.0])
    submaps = [Submap(k, k, scan(t, rng, feature=True), None) for k, t in enumerate(truth)]
    drift = pose(0.25, -0.2, 1.0, z=0.0)
    poses = np.stack(truth[:3] + [drift @ t for t in truth[3:]])
    calls = []
    search = search_loops(
        submaps, poses, travelled, travelled.copy(), lambda i, j: covariance(0.3),
        LoopAdvanced(), OdometryAdvanced(),
        progress=lambda done, total: calls.append((done, total)),
    )  # fmt: skip
    assert search.candidates == 3
    assert calls == [(1, 3), (2, 3), (3, 3)]
    assert sorted((c.i, c.j) for c in search.accepted) == [(0, 5), (1, 4), (2, 3)]
    for c in search.accepted:  # the truth, not the drifted estimate (nor the query's own pass)
        truth_relative = np.linalg.solve(truth[c.i], truth[c.j])
        translation, rotation = errors(truth_relative, c.relative)
        assert translation < 0.1 and rotation < 0.5
        drifted = np.linalg.solve(poses[c.i], poses[c.j])[:3, 3] - truth_relative[:3, 3]
        assert c.shift == pytest.approx(np.linalg.norm(drifted), abs=0.05)
        assert c.shift > 0.1
    summary = json.loads(json.dumps(search.summary()))
    assert summary["candidates"] == 3 and summary["accepted"] == 3 and summary["rejected"] == 0
    assert {(c["i"], c["j"]) for c in summary["closures"]} == {(0, 5), (1, 4), (2, 3)}


def out_and_back() -> tuple[list[Submap], np.ndarray, np.ndarray]:
    """Submaps out and back along the corridor by the first row (the return drifted), their
    estimated poses and the distance travelled at each."""
    rng = np.random.default_rng(4)
    truth = [pose(2.25, y, 90.0) for y in (10.0, 25.0, 40.0)]
    truth += [pose(2.5, y, -90.0) for y in (40.5, 25.5, 10.5)]
    travelled = np.array([0.0, 15.0, 30.0, 70.0, 85.0, 100.0])
    submaps = [Submap(k, k, scan(t, rng, feature=True), None) for k, t in enumerate(truth)]
    poses = np.stack(truth[:3] + [pose(0.25, -0.2, 1.0, z=0.0) @ t for t in truth[3:]])
    return submaps, poses, travelled


def test_pairs_sharing_a_target_prepare_it_once_and_threads_change_no_result(monkeypatch) -> None:
    """Every return submap a candidate of every outbound one: the 9 pairs need 3 targets, made
    of 3 submaps' pieces, each piece estimated once."""
    submaps, poses, travelled = out_and_back()
    wide = LoopAdvanced(
        search_radius=40.0, min_time_gap=40.0, min_distance_gap=40.0, until_closed=False
    )
    built = []

    class Counted(search_module.LoopTarget):
        def __init__(self, *args) -> None:
            built.append(args[0].shape[0])
            super().__init__(*args)

    monkeypatch.setattr(search_module, "LoopTarget", Counted)
    pieces = []

    def counted_piece(points, config):
        pieces.append(points.shape[0])
        return verification.target_piece(points, config)

    monkeypatch.setattr(target_pieces, "target_piece", counted_piece)
    found = {}
    for threads in (1, 2):
        found[threads] = search_loops(
            submaps, poses, travelled, travelled.copy(), lambda i, j: covariance(0.3),
            wide, OdometryAdvanced(threads=threads),
        )  # fmt: skip
    one, two = found[1], found[2]
    assert one.candidates == 9 and len(built) == 2 * 3
    assert len(pieces) == 2 * 3  # submaps 0-2, whichever targets they join
    order = [(c.i, c.j) for c in one.accepted]
    pairs = candidate_pairs(
        submaps, poses, travelled, travelled.copy(), lambda i, j: covariance(0.3), wide
    )
    assert len(order) >= 3 and order == [(i, j) for i, j, _ in pairs if (i, j) in order]
    assert [(c.i, c.j) for c in two.accepted] == order
    assert [(r.i, r.j, r.reason) for r in two.rejected] == [
        (r.i, r.j, r.reason) for r in one.rejected
    ]
    for a, b in zip(one.accepted, two.accepted, strict=True):
        np.testing.assert_allclose(a.relative, b.relative, atol=1e-9)


def test_a_query_closed_by_its_nearest_target_skips_the_farther_ones() -> None:
    submaps, poses, travelled = out_and_back()
    config = LoopAdvanced(search_radius=40.0, min_time_gap=40.0, min_distance_gap=40.0)
    calls = []
    search = search_loops(
        submaps, poses, travelled, travelled.copy(), lambda i, j: covariance(0.3), config,
        OdometryAdvanced(), progress=lambda done, total: calls.append((done, total)),
    )  # fmt: skip
    assert search.candidates == 9
    assert sorted((c.i, c.j) for c in search.accepted) == [(0, 5), (1, 4), (2, 3)]  # the nearest
    assert search.skipped == 6 and not search.rejected
    assert calls[-1] == (9, 9)
    assert search.summary()["skipped"] == 6


def test_summary_counts_rejections_by_reason() -> None:
    search = LoopSearch(
        candidates=3,
        rejected=[LoopRejection(0, 5, "no overlap"), LoopRejection(1, 5, "no overlap")],
        accepted=[LoopClosure(2, 5, np.eye(4), 0.9, 0.8, 0.03, 0.4, 1.2)],
    )
    summary = json.loads(json.dumps(search.summary(), allow_nan=False))  # strict JSON
    assert summary["rejected_by_reason"] == {"no overlap": 2}
    assert summary["closures"] == [
        {
            "i": 2,
            "j": 5,
            "fitness": 0.9,
            "shift": 0.4,
            "mahalanobis": 1.2,
            "relative_tum": [0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 1.0],
        }
    ]
    assert summary["rejections"][0] == {
        "i": 0,
        "j": 5,
        "reason": "no overlap",
        "fitness": None,
        "shift": None,
        "mahalanobis": None,
        "residual": None,
    }


@pytest.mark.parametrize("kernel", ["cauchy", "huber"])
def test_closure_factor_is_exact_at_the_measurement_and_robust_far_from_it(kernel: str) -> None:
    config = LoopAdvanced(kernel=kernel)
    relative = pose(1.0, 4.5, 30.0, z=0.1)
    closure = LoopClosure(2, 9, relative, 0.9, 0.9, 0.03, 0.2, 0.5)
    factor = closure_factor(closure, config)
    assert list(factor.keys()) == [X(2), X(9)]
    values = gtsam.Values()
    values.insert(X(2), gtsam.Pose3(np.eye(4)))
    values.insert(X(9), gtsam.Pose3(relative))
    assert factor.error(values) < 1e-12

    sigmas = np.r_[[config.sigma_rotation] * 3, [config.sigma_translation] * 3]
    gaussian = gtsam.BetweenFactorPose3(
        X(2), X(9), gtsam.Pose3(relative), gtsam.noiseModel.Diagonal.Sigmas(sigmas)
    )

    def both(offset: float) -> tuple[float, float]:
        moved = gtsam.Values()
        moved.insert(X(2), gtsam.Pose3(np.eye(4)))
        moved.insert(X(9), gtsam.Pose3(relative @ pose(offset, 0.0, 0.0, z=0.0)))
        return factor.error(moved), gaussian.error(moved)

    robust, plain = both(0.02)  # 0.2 sigma: quadratic, like the Gaussian
    assert robust == pytest.approx(plain, rel=0.05)
    robust, plain = both(4.5)  # one row off: 45 sigmas
    assert robust < 0.1 * plain
    # at 45 whitened sigmas the kernel's weight is small (a Gaussian's is 1 everywhere)
    assert closure_noise(config, closure_information(closure, config)).robust().weight(45.0) < 0.1


def test_icp_stops_at_the_configured_convergence(middle) -> None:
    """A loose tolerance stops each stage after its first iteration, short of the default's pose."""
    target, query, truth = middle
    start = truth @ pose(0.3, 0.2, 2.0, z=0.0)
    ends = {}
    for convergence in (1e-5, 1.0):
        config = LoopAdvanced(convergence=convergence)
        query_points = verification._downsample(query, config.query_voxel, config.max_query_points)
        target_prepared = LoopTarget.of(target, config, OdometryAdvanced())
        registration = verification._Registration(
            target_prepared, query_points, start, covariance(0.3), config
        )
        ends[convergence] = errors(truth, registration.register(start))[0]
    assert ends[1e-5] < 0.05 < ends[1.0]


def test_the_final_gaussian_alignment_sharpens_a_solution_and_keeps_its_guard(middle) -> None:
    target, query, truth = middle
    off = truth @ pose(0.08, 0.1, 0.5, z=0.05)  # where ICP might stop: 14 cm, half a degree
    gaussians = LoopTarget.of(target, LoopAdvanced(), OdometryAdvanced()).gaussians
    refined = _refined(gaussians, query, off, LoopAdvanced(), OdometryAdvanced())
    assert errors(truth, refined)[0] < 0.02
    tight = LoopAdvanced(inlier_distance=0.01)  # it would move farther than this: ICP's pose kept
    np.testing.assert_array_equal(_refined(gaussians, query, off, tight, OdometryAdvanced()), off)


def test_the_final_alignment_uses_the_odometry_gaussians(middle, monkeypatch) -> None:
    """Its voxel and spacings are the odometry's configured ones, not a copy of their defaults."""
    target, query, truth = middle
    built: list[float] = []

    class Recorded(verification.GaussianMap):
        def __init__(self, voxel: float, radius: float) -> None:
            built.append(voxel)
            super().__init__(voxel, radius)

    monkeypatch.setattr(verification, "GaussianMap", Recorded)
    odometry = OdometryAdvanced(refine_voxel=0.7, refine_sample=0.3, refine_map_sample=0.2)
    gaussians = LoopTarget.of(target, LoopAdvanced(), odometry).gaussians
    refined = _refined(
        gaussians, query, truth @ pose(0.08, 0.1, 0.5, z=0.05), LoopAdvanced(), odometry
    )
    assert built == [0.7]
    assert errors(truth, refined)[0] < 0.03
