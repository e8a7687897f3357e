"""Classify the final map, tile by tile, with the pre-filters' own segmentation: the ground
from the filters' local ground (`ground.tile_ground`), vegetation classes by height above it,
panels and poles from `panel_pole`'s `panel_points` and `pole_points` run on the tile.

API for other code (e.g. the as-built layout), on a cloud held in memory (local frame, z up):

    classify(points: np.ndarray, config: SegmentConfig | None = None) -> np.ndarray
        (N,) uint8 ASPRS class per point (codes in `slam.export.classes`)
    segment(points: np.ndarray, config: SegmentConfig | None = None) -> Segmentation
        .classes (N,) uint8, .height (N,) float64 m above the ground,
        .ground: GroundModel (evaluate with .at(x, y); see `slam.export.ground`)

The exporter streams a map larger than memory through `segment_tile`, one tile at a time.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from frontends.builtin.panel_pole import PanelPoleConfig, panel_points, pole_points
from slam.export import classes as cls
from slam.export.ground import GroundModel, tile_ground
from slam.export.tiles import Tiling, group_by_tile

VIEW_BELOW = 30.0  # m: panel_pole judges planes as seen from here under the tile's ground


def _map_panel_pole() -> PanelPoleConfig:
    """`panel_pole`'s settings for a map tile: more rows in view than a scan has, and pole
    points start above the ground band."""
    return PanelPoleConfig(reference="local", max_rows=16, min_pole_height=0.15)


@dataclass(frozen=True)
class SegmentConfig:
    """How the map is cut into tiles and where the class boundaries lie."""

    tile: float = 25.0  # m, side of a tile
    margin: float = 5.0  # m of neighbouring points each tile sees around it
    ground_cell: float = 0.5  # m, cell of the ground model
    seed_cell: float = 0.5  # m, cell whose lowest return seeds the ground
    seed_band: float = 0.1  # m above that lowest return: ground seeds
    ground_distance: float = 0.1  # m: points this close to the ground model are ground
    below_ground: float = 0.3  # m: points farther below the ground are unclassified
    panel_pole: PanelPoleConfig = field(default_factory=_map_panel_pole)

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
    context: np.ndarray, core: np.ndarray, key: tuple[int, int], c: SegmentConfig
) -> Segmentation:
    """Classes and heights of the points `context[core]` of tile `key`, seen with the points
    of its margin (`context`, local frame); the ground model covers the tile and its margin."""
    tiling = c.tiling
    lower, upper = tiling.box(key)
    ground = tile_ground(
        context, lower - c.margin, upper + c.margin, c.ground_cell, c.seed_band, c.seed_cell
    )
    height = ground.height_above(context)
    classes = height_classes(height, c)
    if len(context):
        view = np.r_[(lower + upper) / 2, context[:, 2].min() - VIEW_BELOW]
        seen = context - view
        panel = panel_points(seen, height, c.panel_pole)
        classes[pole_points(seen, height, panel, c.panel_pole)] = cls.POLE
        classes[panel] = cls.PANEL
    return Segmentation(classes[core], height[core], ground)


def segment(points: np.ndarray, config: SegmentConfig | None = None) -> Segmentation:
    """Classes, heights and the ground model of a cloud held in memory, tile by tile."""
    c = config or SegmentConfig()
    points = np.asarray(points, dtype=np.float64).reshape(-1, 3)
    classes = np.zeros(len(points), np.uint8)
    height = np.zeros(len(points))
    if len(points) == 0:
        return Segmentation(
            classes, height, GroundModel.empty(np.zeros(2), np.zeros(2), c.ground_cell)
        )
    tiling = c.tiling
    ground = GroundModel.empty(points.min(axis=0), points.max(axis=0), c.ground_cell)
    by_tile = group_by_tile(tiling.keys(points))
    for key, members in by_tile.items():
        near = np.concatenate([by_tile[k] for k in tiling.neighbours(key) if k in by_tile])
        near = near[tiling.in_margin(points[near], key)]
        core = np.isin(near, members)
        part = segment_tile(points[near], core, key, c)
        classes[near[core]] = part.classes
        height[near[core]] = part.height
        ground.paste(part.ground, *tiling.box(key))
    return Segmentation(classes, height, ground)


def classify(points: np.ndarray, config: SegmentConfig | None = None) -> np.ndarray:
    """(N,) uint8 ASPRS class of each point of a cloud held in memory."""
    return segment(points, config).classes
