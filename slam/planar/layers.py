"""Layered 2D scans into 3D (the swiftlet-house study): scans taken at known heights stacked into
a cloud, optionally placed on a known wall map by ICP, cleaned with the voxel and statistical
outlier filters; per layer, the wall line (RANSAC, least truncated RMSE) and the objects that
stand out from it by more than L, a circle fitted to each; objects linked over the layers."""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
from pydantic import BaseModel, ConfigDict, Field

from frontends.builtin.simple import (
    StatisticalOutlier,
    StatisticalOutlierConfig,
    Voxel,
    VoxelConfig,
)
from frontends.clustering import dbscan_labels
from slam.io.records import Scan
from slam.planar.circles import Circle, fit_circle
from slam.planar.icp2d import Placement, icp_to_walls, transform
from slam.planar.lines import Line, ransac_line


class LayersConfig(BaseModel):
    """What `slam layers` does; written next to its results as config.yaml."""

    model_config = ConfigDict(extra="forbid")
    object_distance: float = Field(
        0.010, gt=0, description="m: points farther than this from the wall are objects (L)"
    )
    wall_inlier_distance: float = Field(0.005, gt=0, description="m, RANSAC's inlier band")
    voxel: float = Field(0.0, ge=0, description="m, voxel downsampling (0: off)")
    outlier_neighbors: int = Field(8, ge=1, description="statistical outlier removal: k")
    outlier_std: float = Field(3.0, ge=0, description="statistical outlier removal (0: off)")
    max_object_distance: float = Field(
        0.25, gt=0, description="m: points farther from the wall than this are not on it"
    )
    centre_on_wall: bool = Field(
        True, description="fit circles with their centre on the wall line (half-cups on it)"
    )
    max_radius: float = Field(0.2, gt=0, description="m: larger circles are not objects")
    cluster_eps: float = Field(0.012, gt=0, description="m, DBSCAN eps for objects per layer")
    cluster_min_points: int = Field(4, ge=1, description="DBSCAN min_samples for objects")
    min_circle_points: int = Field(6, ge=3, description="an object needs this many points")
    link_distance: float = Field(
        0.03, gt=0, description="m: circles of neighbouring layers this close are one object"
    )
    icp_max_distance: float = Field(0.15, gt=0, description="m, ICP's correspondence cut-off")
    seed: int = 0


@dataclass
class LayerResult:
    height: float
    points: np.ndarray  # (N, 2) in the map frame, after cleaning
    scanner: np.ndarray  # (x, y) of the scanner in the map frame
    wall: Line | None
    wall_rmse: float
    circles: list[Circle] = field(default_factory=list)
    placement: Placement | None = None


@dataclass
class TrackedObject:
    heights: list[float]
    radii: list[float]
    centres: list[np.ndarray]

    @property
    def max_radius(self) -> float:
        return float(max(self.radii))

    def to_dict(self) -> dict:
        centre = np.mean(self.centres, axis=0)
        return {
            "centre": centre.tolist(),
            "height_from": float(min(self.heights)),
            "height_to": float(max(self.heights)),
            "layers": len(self.heights),
            "max_radius_m": self.max_radius,
            "median_radius_m": float(np.median(self.radii)),
            "per_layer": [
                {"height": h, "radius_m": r, "centre": c.tolist()}
                for h, r, c in zip(self.heights, self.radii, self.centres, strict=True)
            ],
        }


def place_layers(
    scans: list[np.ndarray], walls: np.ndarray | None, config: LayersConfig
) -> tuple[list[np.ndarray], list[np.ndarray], list[Placement | None]]:
    """Each scan in the map frame: ICP on the wall map where there is one (each layer starting
    from the previous layer's pose), else as recorded. Also the scanner positions."""
    placed, scanners, placements = [], [], []
    pose = np.zeros(3)
    for scan in scans:
        placement = None
        if walls is not None:
            placement = icp_to_walls(scan, walls, pose, config.icp_max_distance)
            pose = placement.pose
        placed.append(transform(scan, pose))
        scanners.append(pose[:2].copy())
        placements.append(placement)
    return placed, scanners, placements


def clean(points3d: np.ndarray, config: LayersConfig) -> np.ndarray:
    """Mask of the stacked cloud's points kept by voxel downsampling and outlier removal."""
    keep = np.ones(len(points3d), bool)
    if config.voxel > 0:
        keep &= Voxel(VoxelConfig(size=config.voxel)).keep(Scan(0.0, points3d))
    if config.outlier_std > 0:
        idx = np.flatnonzero(keep)
        sor = StatisticalOutlier(
            StatisticalOutlierConfig(
                neighbors=config.outlier_neighbors, std_ratio=config.outlier_std
            )
        )
        keep[idx] = sor.keep(Scan(0.0, points3d[idx]))
    return keep


def layer_objects(
    points: np.ndarray, scanner: np.ndarray, config: LayersConfig, rng: np.random.Generator
) -> tuple[Line | None, float, list[Circle]]:
    """The wall line of one layer and a circle per object standing out from it toward the
    scanner by more than `object_distance`."""
    fit = ransac_line(points, config.wall_inlier_distance, rng, "rmse", min_inliers=10)
    if fit is None:
        return None, float("nan"), []
    line = fit.line
    if line.distance(scanner[None])[0] < 0:  # the normal points into the room
        line = Line(-line.normal, -line.offset)
    depth = line.distance(points)
    out = points[(depth > config.object_distance) & (depth <= config.max_object_distance)]
    circles: list[Circle] = []
    if len(out):
        labels = dbscan_labels(
            np.column_stack([out, np.zeros(len(out))]),
            config.cluster_eps,
            config.cluster_min_points,
        )
        for k in range(labels.max() + 1):
            members = out[labels == k]
            if len(members) >= config.min_circle_points:
                on_wall = (line.point_at(0.0), line.direction) if config.centre_on_wall else None
                circle = fit_circle(members, on_wall)
                if circle is not None and circle.radius <= config.max_radius:
                    circles.append(circle)
    circles.sort(key=lambda c: float(line.along(c.centre[None])[0]))
    return line, fit.rmse, circles


def link_objects(layers: list[LayerResult], link_distance: float) -> list[TrackedObject]:
    """Circles of successive layers whose centres lie within `link_distance` are one object."""
    objects: list[TrackedObject] = []
    open_objects: list[TrackedObject] = []
    for layer in sorted(layers, key=lambda lr: lr.height):
        still_open = []
        taken = set()
        for obj in open_objects:
            best, best_d = None, link_distance
            for k, circle in enumerate(layer.circles):
                d = float(np.linalg.norm(circle.centre - obj.centres[-1]))
                if k not in taken and d <= best_d:
                    best, best_d = k, d
            if best is not None:
                taken.add(best)
                c = layer.circles[best]
                obj.heights.append(layer.height)
                obj.radii.append(c.radius)
                obj.centres.append(c.centre)
                still_open.append(obj)
        for k, circle in enumerate(layer.circles):
            if k not in taken:
                obj = TrackedObject([layer.height], [circle.radius], [circle.centre])
                objects.append(obj)
                still_open.append(obj)
        open_objects = still_open
    return objects


def analyse_layers(
    scans: list[np.ndarray],
    heights: list[float],
    config: LayersConfig,
    walls: np.ndarray | None = None,
) -> tuple[np.ndarray, list[LayerResult], list[TrackedObject]]:
    """The cleaned 3D cloud (x, y, height), each layer's wall and circles, and the objects."""
    if len(scans) != len(heights):
        raise ValueError(f"{len(scans)} scans but {len(heights)} heights")
    placed, scanners, placements = place_layers(scans, walls, config)
    layer_of = np.concatenate([np.full(len(p), k) for k, p in enumerate(placed)])
    cloud = np.column_stack([np.concatenate(placed), np.asarray(heights)[layer_of]])
    keep = clean(cloud, config)
    cloud, layer_of = cloud[keep], layer_of[keep]
    rng = np.random.default_rng(config.seed)
    layers = []
    for k, height in enumerate(heights):
        pts = cloud[layer_of == k, :2]
        line, rmse, circles = layer_objects(pts, scanners[k], config, rng)
        layers.append(LayerResult(height, pts, scanners[k], line, rmse, circles, placements[k]))
    return cloud, layers, link_objects(layers, config.link_distance)
