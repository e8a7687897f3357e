"""A loop closure candidate verified so that a solar park's aliasing cannot fool it.

Every row of a park looks like the next, so ICP started one row over converges one row over
with an excellent fit. A closure is therefore registered not only from the estimate but from a
grid of horizontal offsets covering the uncertainty gate, and the distinct solutions are
compared: the best must fit well, lie inside the gate (Mahalanobis, translation and yaw), and no
other solution inside the gate may fit nearly as well, else the closure is ambiguous and dropped.
Fitness is scored off the ground, which fits at any shift and would hide which row matched.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass
from math import erf, sqrt

import gtsam
import numpy as np
from scipy.spatial import cKDTree

from slam.config.loops import LoopAdvanced
from slam.config.odometry import OdometryAdvanced
from slam.geometry.nearest_grid import NearestGrid
from slam.geometry.voxel_hash import first_in_voxel
from slam.loops.chi2 import chi2_quantile
from slam.loops.closure import LoopClosure, LoopRejection
from slam.loops.factor import closure_sigmas
from slam.loops.point_to_plane import point_to_plane_icp
from slam.odometry.degeneracy import degeneracy_weighted_information
from slam.odometry.gaussian_map import GaussianMap

_GATED = [2, 3, 4, 5]  # yaw, x, y, z in GTSAM's (rotation, translation) tangent order
_GROUND_CELL = 2.0  # m: cells whose lowest point is taken as the ground
_MIN_SCORED = 50  # fewer non-ground points than this: score all points
GRID_CELLS_PER_VOXEL = 2  # the ICP's pairing grid: cells of two target voxels


@dataclass
class _Solution:
    pose: np.ndarray
    fitness: float
    overlap: float
    rmse: float
    d2: float  # squared Mahalanobis distance of the correction


def _gate_chi2(config: LoopAdvanced, dof: int) -> float:
    """The chi-square bound holding as much probability as +-gate sigmas in one dimension."""
    return chi2_quantile(erf(config.gate / sqrt(2.0)), dof)


def _downsample(points: np.ndarray, voxel: float, limit: int | None = None) -> np.ndarray:
    """One point per voxel, then at most `limit` of them drawn at random (seeded)."""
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


def _hypotheses(covariance: np.ndarray, config: LoopAdvanced) -> list[np.ndarray]:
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


def _grid_starts(estimate: np.ndarray, covariance: np.ndarray, config: LoopAdvanced) -> list:
    """The estimate moved by each hypothesis offset, in j's frame."""
    starts = []
    for offset in _hypotheses(covariance, config):
        start = estimate.copy()
        start[:3, 3] += estimate[:3, :2] @ offset
        starts.append(start)
    return starts


def _correction_d2(estimate: np.ndarray, pose: np.ndarray, innovation: np.ndarray) -> float:
    """Squared Mahalanobis distance of the registered pose from the estimate, in the relative
    pose's tangent space (yaw and translation: roll and pitch are held by gravity anyway)."""
    xi = gtsam.Pose3.Logmap(gtsam.Pose3(estimate).between(gtsam.Pose3(pose)))[_GATED]
    return float(xi @ np.linalg.solve(innovation, xi))


@dataclass
class TargetPiece:
    """One submap's share of a target, in its own frame: thinned to the target voxel, with the
    point normals estimated on it (made once per submap, whatever target it joins)."""

    points: np.ndarray
    normals: np.ndarray

    def moved(self, pose: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Points and normals in the frame where the submap's frame has `pose`."""
        rotation = pose[:3, :3]
        return self.points @ rotation.T + pose[:3, 3], self.normals @ rotation.T


def target_piece(points: np.ndarray, config: LoopAdvanced) -> TargetPiece:
    import open3d as o3d  # here: a second of start-up, and most runs verify no candidate

    thinned = _downsample(points, config.target_voxel)
    cloud = o3d.geometry.PointCloud(o3d.utility.Vector3dVector(thinned))
    if thinned.shape[0] >= 10:  # fewer: too few to verify against (see `verify`)
        cloud.estimate_normals(o3d.geometry.KDTreeSearchParamHybrid(3 * config.target_voxel, 20))
        return TargetPiece(thinned, np.asarray(cloud.normals))
    return TargetPiece(thinned, np.zeros_like(thinned))


class LoopTarget:
    """A target prepared once for every query verified against it: its pieces' points (one per
    target voxel, the first piece's where they overlap) and normals, a k-d tree, a grid that
    pairs the ICP's points faster within its few-cell bounds, and (on first use) the voxel
    Gaussians of the refinement, built from the `raw` points."""

    def __init__(
        self,
        raw: np.ndarray,
        points: np.ndarray,
        normals: np.ndarray,
        config: LoopAdvanced,
        odometry: OdometryAdvanced,
    ) -> None:
        keep = first_in_voxel(points, config.target_voxel)
        self.raw, self.odometry = raw, odometry
        self.points = np.ascontiguousarray(points[keep], dtype=np.float64)
        self.normals = np.ascontiguousarray(normals[keep], dtype=np.float64)
        self.tree = cKDTree(self.points)
        cell = GRID_CELLS_PER_VOXEL * config.target_voxel
        fits = NearestGrid.fits(self.points, cell)
        self.pairing = NearestGrid(self.points, cell) if fits else self.tree  # for ICP
        self._gaussians: GaussianMap | None = None

    @classmethod
    def of(cls, raw: np.ndarray, config: LoopAdvanced, odometry: OdometryAdvanced) -> LoopTarget:
        """The target of one cloud, its normals estimated on the whole."""
        piece = target_piece(raw, config)
        return cls(raw, piece.points, piece.normals, config, odometry)

    @property
    def gaussians(self) -> GaussianMap:
        """Voxel Gaussians of the target, as the odometry aligns scans against."""
        if self._gaussians is None:
            self._gaussians = GaussianMap(self.odometry.refine_voxel, radius=np.inf)
            sample = _downsample(self.raw, self.odometry.refine_map_sample)
            self._gaussians.insert(sample, np.zeros(3))
        return self._gaussians


class _Registration:
    """The query registered onto the target from a start, and each result scored: the fraction
    of shared, non-ground query points on the target, the overlap, the point-to-plane RMSE and
    the correction's distance from the estimate in the gate's sigmas."""

    def __init__(
        self,
        target: LoopTarget,
        query: np.ndarray,
        estimate: np.ndarray,
        covariance: np.ndarray,
        config: LoopAdvanced,
    ) -> None:
        self.target, self.query, self.estimate, self.config = target.points, query, estimate, config
        self.tree, self.pairing, self.normals = target.tree, target.pairing, target.normals
        self.scored = _above_ground(query, config.ground_height)
        if self.scored.sum() < _MIN_SCORED:
            self.scored[:] = True
        noise = closure_sigmas(config) ** 2
        gated = np.ix_(_GATED, _GATED)
        self.innovation = (np.asarray(covariance, dtype=np.float64) + np.diag(noise))[gated]
        self.bound = _gate_chi2(config, len(_GATED))

    def register(self, start: np.ndarray) -> np.ndarray:
        """Point-to-plane ICP twice: with correspondences up to the hypothesis spacing (the
        grid's cells are covered), then up to twice the inlier distance (precision)."""
        config, pose = self.config, start
        for distance in (config.hypothesis_spacing, 2 * config.inlier_distance):
            pose = point_to_plane_icp(
                self.query,
                self.pairing,
                self.normals,
                pose,
                distance,
                config.iterations,
                config.convergence,
            )  # fmt: skip
        return pose

    def score(self, pose: np.ndarray) -> _Solution:
        config = self.config
        moved = self.query @ pose[:3, :3].T + pose[:3, 3]
        distance, nearest = self.tree.query(moved, distance_upper_bound=config.overlap_distance)
        shared = np.isfinite(distance)
        inlier = distance <= config.inlier_distance
        counted = shared & self.scored
        fitness = inlier[counted].sum() / max(counted.sum(), 1)
        residual = np.einsum(  # point to plane: what the registration minimised
            "ij,ij->i",
            moved[inlier] - self.target[nearest[inlier]],
            self.normals[nearest[inlier]],
        )
        rmse = np.sqrt(np.mean(residual**2)) if inlier.any() else np.inf
        d2 = _correction_d2(self.estimate, pose, self.innovation)
        return _Solution(pose, float(fitness), float(shared.mean()), float(rmse), d2)

    def solutions(self, starts: Sequence[np.ndarray]) -> list[_Solution]:
        """Distinct solutions, the best fitting first: a start near a solution already found
        would converge to it and is skipped."""
        found: list[_Solution] = []
        for start in starts:
            if any(
                np.linalg.norm(s.pose[:3, 3] - start[:3, 3]) < self.config.distinct_distance
                for s in found
            ):
                continue
            pose = self.register(start)
            if np.all(np.isfinite(pose)):
                found.append(self.score(np.asarray(pose)))
        found.sort(key=lambda s: s.fitness, reverse=True)
        return found


def _rejection(
    solutions: list[_Solution], shift: float, bound: float, config: LoopAdvanced, i, j
) -> LoopRejection | None:
    """Why the best solution (`shift` m from the estimate) is not a closure (fit, overlap, gate,
    a rival), or None."""
    best = solutions[0]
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
    return None


def verify(
    target_points: np.ndarray | LoopTarget,
    query_points: np.ndarray,
    estimate: np.ndarray,
    covariance: np.ndarray,
    config: LoopAdvanced,
    odometry: OdometryAdvanced,
    i: int = -1,
    j: int = -1,
    starts: Sequence[np.ndarray] = (),
) -> LoopClosure | LoopRejection:
    """Register the query (j's frame) onto the target (i's frame) from the estimate (j in i) and
    from offsets covering the gate; accept the best solution only if it fits, lies inside the gate
    and no distinct solution inside the gate fits nearly as well. `covariance` is j relative to i
    (GTSAM's rotation-then-translation tangent, in the relative pose's frame); `i` and `j` only
    label the result.

    The gate is chi-square on (yaw, x, y, z) of the correction, with the innovation covariance:
    the relative covariance plus the closure's own noise (so a tight estimate does not reject
    the registration's centimetres). `starts` (j in i, from place recognition) are tried first;
    the gate still measures every solution from the estimate. A `LoopTarget` given for the
    target is reused as prepared (queries against the same target share it)."""
    if isinstance(target_points, LoopTarget):
        target = target_points
    else:
        target = LoopTarget.of(target_points, config, odometry)
    query = _downsample(query_points, config.query_voxel, config.max_query_points)
    if target.points.shape[0] < 10 or query.shape[0] < 10:
        return LoopRejection(i, j, "registration failed")
    registration = _Registration(target, query, estimate, covariance, config)
    solutions = registration.solutions([*starts, *_grid_starts(estimate, covariance, config)])
    if not solutions:
        return LoopRejection(i, j, "registration failed")
    best = solutions[0]
    shift = float(np.linalg.norm(best.pose[:3, 3] - estimate[:3, 3]))
    rejection = _rejection(solutions, shift, registration.bound, config, i, j)
    if rejection is not None:
        return rejection
    refined = _refined(target.gaussians, query_points, best.pose, config, odometry)
    information = _registration_information(
        query, refined, registration.tree, registration.normals, config
    )
    return LoopClosure(
        i, j, refined, best.fitness, best.overlap, best.rmse, shift, sqrt(best.d2), information
    )


def _refined(
    gaussians: GaussianMap,
    query_points: np.ndarray,
    pose: np.ndarray,
    config: LoopAdvanced,
    odometry: OdometryAdvanced,
) -> np.ndarray:
    """The accepted solution aligned once more, against voxel Gaussians of the target (as the
    odometry aligns scans): point-to-plane ICP on foliage seen from the other side of a row
    leans on its near faces, the Gaussians lean on thin structure. Kept only if it stays
    within the inlier distance of the ICP solution."""
    sample = _downsample(query_points, odometry.refine_sample)
    alignment = gaussians.align(sample, pose, iterations=20)
    moved = np.linalg.norm(alignment.pose[:3, 3] - pose[:3, 3])
    return alignment.pose if alignment.used >= 6 and moved <= config.inlier_distance else pose


def _registration_information(
    query: np.ndarray, pose: np.ndarray, tree: cKDTree, normals: np.ndarray, config: LoopAdvanced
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
    sigmas = closure_sigmas(config)
    whitened = sigmas[:, None] * hessian * sigmas[None, :]
    firmest = float(np.linalg.eigvalsh(whitened).max()) if inlier.any() else 0.0
    if firmest <= 0:
        return np.diag(1.0 / sigmas**2)
    information, _ = degeneracy_weighted_information(
        hessian, sigmas, config.degenerate_ratio * firmest, config.min_weight
    )
    return information
