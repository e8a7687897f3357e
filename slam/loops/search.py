"""Loop closure between submaps: candidates from the current estimate and its uncertainty, then a
verification that a solar park's aliasing cannot fool.

Every row of a park looks like the next, so ICP started one row over converges one row over
with an excellent fit. A closure is therefore registered not only from the estimate but from a
grid of horizontal offsets covering the uncertainty gate, and the distinct solutions are
compared: the best must fit well, lie inside the gate (Mahalanobis, translation and yaw), and no
other solution inside the gate may fit nearly as well, else the closure is ambiguous and dropped.
Fitness is scored off the ground, which fits at any shift and would hide which row matched.
"""

from __future__ import annotations

from collections import Counter
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field
from math import erf, sqrt

import gtsam
import numpy as np
import open3d as o3d
from gtsam.symbol_shorthand import X
from scipy.spatial import cKDTree
from scipy.spatial.transform import Rotation
from scipy.stats import chi2

from slam.config.loops import LoopConfig
from slam.config.odometry import OdometryConfig
from slam.geometry.voxel_hash import first_in_voxel
from slam.graph.submaps import Submap
from slam.loops.place_recognition import PlaceMatch
from slam.odometry.degeneracy import degeneracy_weighted_information
from slam.odometry.gaussian_map import GaussianMap

INCONSISTENT = "inconsistent with the graph"  # found after the solve (closure_consistency)
REASONS = (
    "registration failed",
    "no overlap",
    "low fitness",
    "high rmse",
    "beyond uncertainty",
    "ambiguous (aliasing)",
    INCONSISTENT,
)
_GATED = [2, 3, 4, 5]  # yaw, x, y, z in GTSAM's (rotation, translation) tangent order
_GROUND_CELL = 2.0  # m: cells whose lowest point is taken as the ground
_MIN_SCORED = 50  # fewer non-ground points than this: score all points


@dataclass
class LoopClosure:
    i: int  # target anchor node
    j: int  # query anchor node
    relative: np.ndarray  # 4x4: node j in node i's frame, as registered
    fitness: float
    overlap: float
    rmse: float
    shift: float  # m: registered position of j against the estimate's, in i's frame
    mahalanobis: float  # of the correction (yaw, translation), in sigmas of the innovation
    information: np.ndarray | None = None  # 6x6 over j's own frame; None: the configured sigmas


@dataclass
class LoopRejection:
    i: int
    j: int
    reason: str  # one of REASONS
    fitness: float = float("nan")
    overlap: float = float("nan")
    rmse: float = float("nan")
    shift: float = float("nan")
    mahalanobis: float = float("nan")
    rival_fitness: float = float("nan")  # the ambiguous runner-up's
    rival_shift: float = float("nan")  # m: its distance from the best solution
    residual: float = float("nan")  # sigmas off the solution with every closure (inconsistent)
    relative: np.ndarray | None = None  # 4x4: the best solution, when registration ran


@dataclass
class LoopSearch:
    candidates: int
    accepted: list[LoopClosure] = field(default_factory=list)
    rejected: list[LoopRejection] = field(default_factory=list)
    place_pairs: set[tuple[int, int]] | None = None  # pairs MapClosures proposed; None: not asked

    def summary(self) -> dict:
        """JSON-ready counts and the accepted closures, for run reports."""
        place = None
        if self.place_pairs is not None:
            place = {
                "proposed": len(self.place_pairs),
                "accepted": sum((c.i, c.j) in self.place_pairs for c in self.accepted),
            }
        return {
            "candidates": self.candidates,
            "place_recognition": place,
            "accepted": len(self.accepted),
            "rejected": len(self.rejected),
            "rejected_by_reason": dict(Counter(r.reason for r in self.rejected)),
            "closures": [
                {
                    "i": c.i,
                    "j": c.j,
                    "fitness": round(c.fitness, 4),
                    "shift": round(c.shift, 4),
                    "mahalanobis": round(c.mahalanobis, 3),
                    "relative_tum": _tum(c.relative),
                }
                for c in self.accepted
            ],
            "rejections": [
                {
                    "i": r.i,
                    "j": r.j,
                    "reason": r.reason,
                    **{
                        k: _number(getattr(r, k))
                        for k in ("fitness", "shift", "mahalanobis", "residual")
                    },
                }
                for r in self.rejected
            ],
        }


def _tum(pose: np.ndarray) -> list[float]:
    """x y z qx qy qz qw, the order of a TUM line."""
    quat = Rotation.from_matrix(pose[:3, :3]).as_quat()
    return [round(float(v), 6) for v in (*pose[:3, 3], *quat)]


def _number(value: float) -> float | None:
    """Rounded for a report; None where it was not computed (NaN is not JSON)."""
    return None if np.isnan(value) else round(float(value), 4)


@dataclass
class _Solution:
    pose: np.ndarray
    fitness: float
    overlap: float
    rmse: float
    d2: float  # squared Mahalanobis distance of the correction


def _gate_chi2(config: LoopConfig, dof: int) -> float:
    """The chi-square bound holding as much probability as +-gate sigmas in one dimension."""
    return float(chi2.ppf(erf(config.gate / sqrt(2.0)), dof))


def _translation_sigma(covariance: np.ndarray) -> float:
    """Largest standard deviation of the relative translation (rotation-invariant)."""
    return float(np.sqrt(max(np.linalg.eigvalsh(covariance[3:, 3:]).max(), 0.0)))


def _pairs(
    submaps: list[Submap],
    poses: np.ndarray,
    travelled: np.ndarray,
    stamps: np.ndarray,
    relative_covariance: Callable[[int, int], np.ndarray],
    config: LoopConfig,
) -> list[tuple[int, int, np.ndarray]]:
    """Candidate (i, j, covariance); the covariance is asked only for pairs past both gaps."""
    out = []
    for query in submaps:
        j = query.anchor
        near = []
        for target in submaps:
            i = target.anchor
            if stamps[j] - stamps[i] < config.min_time_gap:
                continue
            if travelled[j] - travelled[i] < config.min_distance_gap:
                continue
            distance = float(np.linalg.norm(poses[j][:2, 3] - poses[i][:2, 3]))
            covariance = config.uncertainty_scale**2 * np.asarray(
                relative_covariance(i, j), dtype=np.float64
            )
            if distance <= config.search_radius + config.gate * _translation_sigma(covariance):
                near.append((distance, i, covariance))
        near.sort(key=lambda item: item[0])
        out.extend((i, j, cov) for _, i, cov in near[: config.max_candidates])
    return out


def find_candidates(
    submaps: list[Submap],
    poses: np.ndarray,
    travelled: np.ndarray,
    stamps: np.ndarray,
    relative_covariance: Callable[[int, int], np.ndarray],
    config: LoopConfig,
) -> list[tuple[int, int]]:
    """Anchor pairs (i earlier, j later) apart in time and in distance travelled, whose estimated
    horizontal distance is within search_radius + gate sigmas (the largest translation sigma of
    j relative to i); per query j the nearest first, at most max_candidates."""
    return [
        (i, j) for i, j, _ in _pairs(submaps, poses, travelled, stamps, relative_covariance, config)
    ]


def _downsample(points: np.ndarray, voxel: float, limit: int | None = None) -> np.ndarray:
    keep = first_in_voxel(points, voxel)
    if limit is not None and keep.size > limit:
        keep = np.sort(np.random.default_rng(0).choice(keep, limit, replace=False))
    return np.ascontiguousarray(points[keep], dtype=np.float64)


def _above_ground(points: np.ndarray, height: float) -> np.ndarray:
    """Mask of the points more than `height` above the lowest point of their horizontal cell."""
    cells = np.floor(points[:, :2] / _GROUND_CELL).astype(np.int64)
    _, inverse = np.unique(cells, axis=0, return_inverse=True)
    inverse = inverse.ravel()
    lowest = np.full(inverse.max() + 1, np.inf)
    np.minimum.at(lowest, inverse, points[:, 2])
    return points[:, 2] > lowest[inverse] + height


def _hypotheses(covariance: np.ndarray, config: LoopConfig) -> list[np.ndarray]:
    """Horizontal offsets (in j's frame) on a grid inside the gate ellipse, the likeliest first;
    with a tight covariance just the estimate itself."""
    horizontal = covariance[3:5, 3:5] + np.eye(2) * config.sigma_translation**2
    info = np.linalg.inv(horizontal)
    reach = config.gate * np.sqrt(np.linalg.eigvalsh(horizontal).max())
    steps = int(np.floor(reach / config.hypothesis_spacing))
    grid = np.arange(-steps, steps + 1) * config.hypothesis_spacing
    offsets = np.stack(np.meshgrid(grid, grid), axis=-1).reshape(-1, 2)
    d2 = np.einsum("ni,ij,nj->n", offsets, info, offsets)
    order = np.argsort(d2, kind="stable")
    order = order[d2[order] <= config.gate**2][: config.max_hypotheses]
    return [offsets[k] for k in order]


def _correction_d2(estimate: np.ndarray, pose: np.ndarray, innovation: np.ndarray) -> float:
    """Squared Mahalanobis distance of the registered pose from the estimate, in the relative
    pose's tangent space (yaw and translation: roll and pitch are held by gravity anyway)."""
    xi = gtsam.Pose3.Logmap(gtsam.Pose3(estimate).between(gtsam.Pose3(pose)))[_GATED]
    return float(xi @ np.linalg.solve(innovation, xi))


def verify(
    target_points: np.ndarray,
    query_points: np.ndarray,
    estimate: np.ndarray,
    covariance: np.ndarray,
    config: LoopConfig,
    odometry: OdometryConfig,
    i: int = -1,
    j: int = -1,
    starts: Sequence[np.ndarray] = (),
) -> LoopClosure | LoopRejection:
    """Register the query (j's frame) onto the target (i's frame) from the estimate (j in i) and
    from offsets covering the gate; accept the best solution only if it fits, lies inside the gate
    and no distinct solution inside the gate fits nearly as well. `covariance` is j relative to i
    (GTSAM's rotation-then-translation tangent, in the relative pose's frame); `i` and `j` only
    label the result.

    Each start is refined by point-to-plane ICP twice: with correspondences up to the hypothesis
    spacing (the grid's cells are covered), then up to twice the inlier distance (precision).

    The gate is chi-square on (yaw, x, y, z) of the correction, with the innovation covariance:
    the relative covariance plus the closure's own noise (so a tight estimate does not reject
    the registration's centimetres). `starts` (j in i, from place recognition) are tried first;
    the gate still measures every solution from the estimate."""
    target = _downsample(target_points, config.target_voxel)
    query = _downsample(query_points, config.query_voxel, config.max_query_points)
    if target.shape[0] < 10 or query.shape[0] < 10:
        return LoopRejection(i, j, "registration failed")
    cloud = o3d.geometry.PointCloud(o3d.utility.Vector3dVector(target))
    cloud.estimate_normals(o3d.geometry.KDTreeSearchParamHybrid(3 * config.target_voxel, 20))
    source = o3d.geometry.PointCloud(o3d.utility.Vector3dVector(query))
    tree = cKDTree(target)
    normals = np.asarray(cloud.normals)
    scored = _above_ground(query, config.ground_height)
    if scored.sum() < _MIN_SCORED:
        scored[:] = True
    noise = _closure_sigmas(config) ** 2
    innovation = (np.asarray(covariance, dtype=np.float64) + np.diag(noise))[np.ix_(_GATED, _GATED)]
    bound = _gate_chi2(config, len(_GATED))

    def score(pose: np.ndarray) -> _Solution:
        moved = query @ pose[:3, :3].T + pose[:3, 3]
        distance, nearest = tree.query(moved, distance_upper_bound=config.overlap_distance)
        shared = np.isfinite(distance)
        inlier = distance <= config.inlier_distance
        counted = shared & scored
        fitness = inlier[counted].sum() / max(counted.sum(), 1)
        residual = np.einsum(  # point to plane: what the registration minimised
            "ij,ij->i", moved[inlier] - target[nearest[inlier]], normals[nearest[inlier]]
        )
        rmse = np.sqrt(np.mean(residual**2)) if inlier.any() else np.inf
        d2 = _correction_d2(estimate, pose, innovation)
        return _Solution(pose, float(fitness), float(shared.mean()), float(rmse), d2)

    point_to_plane = o3d.pipelines.registration.TransformationEstimationPointToPlane()
    criteria = o3d.pipelines.registration.ICPConvergenceCriteria(max_iteration=config.iterations)
    solutions: list[_Solution] = []
    grid = []
    for offset in _hypotheses(covariance, config):
        start = estimate.copy()
        start[:3, 3] += estimate[:3, :2] @ offset
        grid.append(start)
    for start in [*starts, *grid]:
        if any(
            np.linalg.norm(s.pose[:3, 3] - start[:3, 3]) < config.distinct_distance
            for s in solutions
        ):
            continue  # it would converge to a solution already found
        pose = start
        for distance in (config.hypothesis_spacing, 2 * config.inlier_distance):
            pose = o3d.pipelines.registration.registration_icp(
                source, cloud, distance, pose, point_to_plane, criteria
            ).transformation
        if np.all(np.isfinite(pose)):
            solutions.append(score(np.asarray(pose)))
    if not solutions:
        return LoopRejection(i, j, "registration failed")

    solutions.sort(key=lambda s: s.fitness, reverse=True)
    best = solutions[0]
    shift = float(np.linalg.norm(best.pose[:3, 3] - estimate[:3, 3]))
    numbers = {
        "fitness": best.fitness,
        "overlap": best.overlap,
        "rmse": best.rmse,
        "shift": shift,
        "mahalanobis": sqrt(best.d2),
        "relative": best.pose,
    }
    if best.overlap < config.min_overlap:
        return LoopRejection(i, j, "no overlap", **numbers)
    if best.fitness < config.min_fitness:
        return LoopRejection(i, j, "low fitness", **numbers)
    if best.rmse > config.max_rmse:
        return LoopRejection(i, j, "high rmse", **numbers)
    if best.d2 > bound:
        return LoopRejection(i, j, "beyond uncertainty", **numbers)
    for rival in solutions[1:]:
        apart = float(np.linalg.norm(rival.pose[:3, 3] - best.pose[:3, 3]))
        if (
            apart > config.distinct_distance
            and rival.d2 <= bound
            and rival.fitness >= config.ambiguity_ratio * best.fitness
        ):
            return LoopRejection(
                i,
                j,
                "ambiguous (aliasing)",
                rival_fitness=rival.fitness,
                rival_shift=apart,
                **numbers,
            )
    refined = _refined(target_points, query_points, best.pose, config, odometry)
    information = _registration_information(query, refined, tree, normals, config)
    return LoopClosure(
        i, j, refined, best.fitness, best.overlap, best.rmse, shift, sqrt(best.d2), information
    )


def _refined(
    target_points: np.ndarray,
    query_points: np.ndarray,
    pose: np.ndarray,
    config: LoopConfig,
    odometry: OdometryConfig,
) -> np.ndarray:
    """The accepted solution aligned once more, against voxel Gaussians of the target (as the
    odometry aligns scans): point-to-plane ICP on foliage seen from the other side of a row
    leans on its near faces, the Gaussians lean on thin structure. Kept only if it stays
    within the inlier distance of the ICP solution."""
    gaussians = GaussianMap(odometry.refine_voxel, radius=np.inf)
    gaussians.insert(_downsample(target_points, odometry.refine_map_sample), np.zeros(3))
    sample = _downsample(query_points, odometry.refine_sample)
    alignment = gaussians.align(sample, pose, iterations=20)
    moved = np.linalg.norm(alignment.pose[:3, 3] - pose[:3, 3])
    return alignment.pose if alignment.used >= 6 and moved <= config.inlier_distance else pose


def _registration_information(
    query: np.ndarray, pose: np.ndarray, tree: cKDTree, normals: np.ndarray, config: LoopConfig
) -> np.ndarray:
    """The closure's information: the configured sigmas, loosened along the directions the
    registration's point-to-plane Hessian leaves weak (along a row, where one submap slides
    over another). Directions with less than `degenerate_ratio` of the firmest direction's
    (whitened) information get proportionally less weight."""
    moved = query @ pose[:3, :3].T + pose[:3, 3]
    distance, nearest = tree.query(moved, distance_upper_bound=config.inlier_distance)
    inlier = np.isfinite(distance)
    m = normals[nearest[inlier]] @ pose[:3, :3]  # target normals in j's frame
    jac = np.hstack([np.cross(query[inlier], m), m])  # d(point-to-plane) / d(right perturbation)
    hessian = jac.T @ jac
    sigmas = _closure_sigmas(config)
    whitened = sigmas[:, None] * hessian * sigmas[None, :]
    firmest = float(np.linalg.eigvalsh(whitened).max()) if inlier.any() else 0.0
    if firmest <= 0:
        return np.diag(1.0 / sigmas**2)
    information, _ = degeneracy_weighted_information(
        hessian, sigmas, config.degenerate_ratio * firmest, config.min_weight
    )
    return information


def _in_frame(submap: Submap, frame: np.ndarray, poses: np.ndarray) -> np.ndarray:
    """The submap's points in the frame of the node whose pose is `frame`."""
    return submap.in_frame(np.linalg.solve(frame, poses[submap.anchor]))


def search_loops(
    submaps: list[Submap],
    poses: np.ndarray,
    travelled: np.ndarray,
    stamps: np.ndarray,
    relative_covariance: Callable[[int, int], np.ndarray],
    config: LoopConfig,
    odometry: OdometryConfig,
    progress: Callable[[int, int], None] | None = None,
    place: Sequence[PlaceMatch] | None = None,
) -> LoopSearch:
    """Candidates, then each verified against submap i and its neighbours, placed in i's frame
    through `poses` (the target then spans the query's extent even where i's does not); a
    neighbour too close to j in time or travel is left out, lest j match its own pass.
    `place` (MapClosures' matches) adds its pairs wherever the estimate puts them, and its
    relative poses as starts."""
    pairs = _pairs(submaps, poses, travelled, stamps, relative_covariance, config)
    index = {s.anchor: k for k, s in enumerate(submaps)}

    def apart(a: int, b: int) -> bool:
        """Anchors a and b far enough apart in time and travel to be different passes."""
        return (
            abs(stamps[a] - stamps[b]) >= config.min_time_gap
            and abs(travelled[a] - travelled[b]) >= config.min_distance_gap
        )

    starts: dict[tuple[int, int], list[np.ndarray]] = {}
    for match in place or ():
        if apart(match.i, match.j):
            starts.setdefault((match.i, match.j), []).append(match.relative)
    known = {(i, j) for i, j, _ in pairs}
    for i, j in sorted(starts.keys() - known):
        covariance = config.uncertainty_scale**2 * np.asarray(relative_covariance(i, j))
        pairs.append((i, j, covariance))
    search = LoopSearch(candidates=len(pairs), place_pairs=None if place is None else set(starts))

    for done, (i, j, covariance) in enumerate(pairs, start=1):
        k = index[i]
        frame = poses[i]
        near = [s for s in submaps[max(k - 1, 0) : k + 2] if s.anchor == i or apart(s.anchor, j)]
        target = np.concatenate([_in_frame(s, frame, poses) for s in near])
        estimate = np.linalg.solve(frame, poses[j])
        result = verify(
            target, submaps[index[j]].points, estimate, covariance, config, odometry, i, j,
            starts.get((i, j), ()),
        )  # fmt: skip
        if isinstance(result, LoopClosure):
            search.accepted.append(result)
        else:
            search.rejected.append(result)
        if progress is not None:
            progress(done, len(pairs))
    return search


def closure_information(closure: LoopClosure, config: LoopConfig) -> np.ndarray:
    """The closure factor's 6x6 information: the registration's, else the configured sigmas."""
    if closure.information is not None:
        return closure.information
    return np.diag(1.0 / _closure_sigmas(config) ** 2)


def _closure_sigmas(config: LoopConfig) -> np.ndarray:
    """The configured closure sigmas, in GTSAM's (rotation, translation) order."""
    return np.r_[[config.sigma_rotation] * 3, [config.sigma_translation] * 3]


def closure_noise(config: LoopConfig, information: np.ndarray) -> gtsam.noiseModel.Base:
    """The closure's information under the robust kernel: a closure that survived verification
    but still disagrees with the rest of the graph pulls only weakly."""
    estimator = {
        "cauchy": gtsam.noiseModel.mEstimator.Cauchy,
        "huber": gtsam.noiseModel.mEstimator.Huber,
    }[config.kernel]
    return gtsam.noiseModel.Robust.Create(
        estimator.Create(config.kernel_width), gtsam.noiseModel.Gaussian.Information(information)
    )


def closure_factor(closure: LoopClosure, config: LoopConfig) -> gtsam.BetweenFactorPose3:
    return gtsam.BetweenFactorPose3(
        X(closure.i),
        X(closure.j),
        gtsam.Pose3(closure.relative),
        closure_noise(config, closure_information(closure, config)),
    )
