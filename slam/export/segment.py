"""Classify the final map, tile by tile: the ground from the whole map's terrain model
(`terrain.map_terrain`, from the lowest returns under the grass), vegetation classes by height
above it, panels as patches of tilted sheet points, poles as thin columns standing alone and rails
as the other bright points just under the panels (`structure`, with intensity thresholds split
from each tile's own points in `intensity_cue`; a map without intensity has no rail points).

API for other code (e.g. the as-built layout), on a cloud held in memory (local frame, z up):

    classify(points: np.ndarray, intensity: np.ndarray | None = None,
             config: SegmentConfig | None = None) -> np.ndarray
        (N,) uint8 ASPRS class per point (codes in `slam.export.classes`)
    segment(points: np.ndarray, intensity: np.ndarray | None = None,
            config: SegmentConfig | None = None) -> Segmentation
        .classes (N,) uint8, .height (N,) float64 m above the ground,
        .ground: GroundModel (evaluate with .at(x, y); see `slam.export.ground`)

The exporter gathers the terrain model in two passes over the map, then streams the map through
`segment_tile`, one tile at a time.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from slam.export import classes as cls
from slam.export.ground import GroundModel
from slam.export.structure import StructureConfig, find_structure
from slam.export.terrain import TerrainConfig, map_terrain
from slam.export.tiles import Tiling, group_by_tile


@dataclass(frozen=True)
class SegmentConfig:
    """How the map is cut into tiles and where the class boundaries lie."""

    tile: float = 25.0  # m, side of a tile
    margin: float = 1.0  # m of neighbouring points each tile sees around it
    ground_distance: float = 0.1  # m: points this close to the ground model are ground
    below_ground: float = 0.3  # m: points farther below the ground are unclassified
    terrain: TerrainConfig = field(default_factory=TerrainConfig)
    structure: StructureConfig = field(default_factory=StructureConfig)

    @property
    def tiling(self) -> Tiling:
        return Tiling(self.tile, self.margin)


@dataclass
class Segmentation:
    classes: np.ndarray  # (N,) uint8
    height: np.ndarray  # (N,) m above the ground
    ground: GroundModel


def height_classes(height: np.ndarray, c: SegmentConfig) -> np.ndarray:
    """Ground, vegetation by height, unclassified below the ground."""
    out = np.full(height.shape, cls.HIGH_VEGETATION, np.uint8)
    out[height < cls.MEDIUM_VEGETATION_TOP] = cls.MEDIUM_VEGETATION
    out[height < cls.LOW_VEGETATION_TOP] = cls.LOW_VEGETATION
    out[np.abs(height) <= c.ground_distance] = cls.GROUND
    out[height < -c.below_ground] = cls.UNCLASSIFIED
    return out


def segment_tile(
    context: np.ndarray,
    intensity: np.ndarray | None,
    core: np.ndarray,
    ground: GroundModel,
    c: SegmentConfig,
) -> Segmentation:
    """Classes and heights of the points `context[core]` of one tile, seen with the points
    of its margin (`context`, local frame, and their `intensity`), over the map's `ground`."""
    height = ground.height_above(context)
    classes = height_classes(height, c)
    found = find_structure(context, height, intensity, c.structure)
    classes[found.rail] = cls.RAIL
    classes[found.pole] = cls.POLE
    classes[found.panel] = cls.PANEL
    return Segmentation(classes[core], height[core], ground)


def segment(
    points: np.ndarray, intensity: np.ndarray | None = None, config: SegmentConfig | None = None
) -> Segmentation:
    """Classes, heights and the ground model of a cloud held in memory (with its points'
    intensity, where known), tile by tile."""
    c = config or SegmentConfig()
    points = np.asarray(points, dtype=np.float64).reshape(-1, 3)
    classes = np.zeros(len(points), np.uint8)
    height = np.zeros(len(points))
    ground = map_terrain(points, c.terrain)
    tiling = c.tiling
    by_tile = group_by_tile(tiling.keys(points))
    for key, members in by_tile.items():
        near = np.concatenate([by_tile[k] for k in tiling.neighbours(key) if k in by_tile])
        near = near[tiling.in_margin(points[near], key)]
        core = np.isin(near, members)
        seen = None if intensity is None else intensity[near]
        part = segment_tile(points[near], seen, core, ground, c)
        classes[near[core]] = part.classes
        height[near[core]] = part.height
    return Segmentation(classes, height, ground)


def classify(
    points: np.ndarray, intensity: np.ndarray | None = None, config: SegmentConfig | None = None
) -> np.ndarray:
    """(N,) uint8 ASPRS class of each point of a cloud held in memory."""
    return segment(points, intensity, config).classes
