"""Intensity thresholds judged from a tile's own points, not from one sensor's scale.

A LiDAR's intensity is each sensor's own number: a calibrated reflectivity on some, a signal
strength that falls with range on others, scaled 0-255, 0-65535 or 0-1, or missing.
What holds across sensors is the order of the materials seen side by side: panel glass mirrors
the beam away and returns little, grass returns a diffuse share, galvanised steel more.
So each point's intensity is taken over the grass's near it (`relative_to_grass`), and a
threshold is a two-class split between the grass of a tile and a sample of structure points
that the geometry picks out there (flat tilted sheets for the glass, columns standing alone for
the steel).
The split is made on the logarithm of the intensity, so that a sensor's scale factor only
shifts the values and the split with them; where a tile's points lie at like ranges from the
path, a range falloff does much the same, and where it spreads the materials into each other
the check below turns the cue off.
Each sample weighs as much as the other, so a tile with much grass and a little glass splits
between the two materials, not within the grass.
The two classes of that split (Otsu's: the cut that parts them most) give the threshold, halfway
in ratio between their median intensities.
The cue counts only where it separates: the two classes' medians lie three of their robust
standard deviations apart, nine in ten grass points lie on the grass's side of the threshold, and a
quarter of the structure sample lies on the other (the sample may hold grass as well, e.g. its
top seen as a sheet far from the path).
Where it does not separate, the caller goes by geometry alone.
"""

from __future__ import annotations

import numpy as np
from scipy import ndimage

MIN_SAMPLE = 10  # points in each sample at least
BINS = 128  # of the log-intensity histogram the split is sought in
GRASS_SIDE = 0.9  # share of the grass on its side of the split at least
STRUCTURE_SIDE = 0.25  # share of the structure sample on the other side at least
SEPARATION = 3.0  # robust standard deviations between the two classes' medians at least


def relative_to_grass(
    xy: np.ndarray, intensity: np.ndarray, grass: np.ndarray, cell: float
) -> np.ndarray | None:
    """Each point's intensity (N,) over the median intensity of the `grass` points (indices)
    in its `cell`-wide square of the plane (`xy`, N by 2), or of the nearest square holding
    grass; None without grass. Points a metre apart lie at like ranges from the sensor, so a
    range falloff cancels in the ratio as a sensor's scale does."""
    if grass.size < MIN_SAMPLE:
        return None
    origin = xy.min(axis=0)
    ij = np.floor((xy - origin) / cell).astype(np.int64)
    shape = tuple(ij.max(axis=0) + 1)
    key = np.ravel_multi_index((ij[grass, 0], ij[grass, 1]), shape)
    order = np.argsort(key, kind="stable")
    cells, starts, counts = np.unique(key[order], return_index=True, return_counts=True)
    values = intensity[grass][order]
    level = np.full(shape, np.nan)
    for k, start, n in zip(cells, starts, counts, strict=True):
        if n >= MIN_SAMPLE:
            level.flat[k] = np.median(values[start : start + n])
    known = np.isfinite(level) & (level > 0)
    if not known.any():
        return None
    nearest = ndimage.distance_transform_edt(~known, return_distances=False, return_indices=True)
    level = level[tuple(nearest)]
    at = ((xy - origin) / cell - 0.5).T  # between the squares' centres, linearly
    return intensity / ndimage.map_coordinates(level, at, order=1, mode="nearest")


def _weighted_median(values: np.ndarray, weights: np.ndarray) -> float:
    order = np.argsort(values)
    held = np.cumsum(weights[order])
    return float(values[order][np.searchsorted(held, 0.5 * held[-1])])


def _median_and_spread(values: np.ndarray, weights: np.ndarray) -> tuple[float, float]:
    """A class's weighted median and its robust standard deviation (1.4826 median absolute
    deviations): a few bright outliers in the grass do not widen it."""
    centre = _weighted_median(values, weights)
    return centre, 1.4826 * _weighted_median(np.abs(values - centre), weights)


def split_from_grass(grass: np.ndarray, structure: np.ndarray, darker: bool) -> float | None:
    """The intensity that parts the `structure` sample's material from the `grass` (1-D
    samples), the structure being `darker` or brighter; None where the samples are too small or
    the intensity does not tell them apart."""
    if grass.size < MIN_SAMPLE or structure.size < MIN_SAMPLE:
        return None
    both = np.r_[grass, structure].astype(np.float64)
    tiny = 1e-6 * float(np.abs(both).max())
    if tiny == 0.0:
        return None
    logs = np.log(np.maximum(both, tiny))
    weights = np.r_[
        np.full(grass.size, 0.5 / grass.size), np.full(structure.size, 0.5 / structure.size)
    ]
    edges = np.linspace(logs.min(), logs.max(), BINS + 1)
    if edges[-1] <= edges[0]:
        return None
    mass = np.histogram(logs, edges, weights=weights)[0]
    centres = 0.5 * (edges[1:] + edges[:-1])
    low = np.cumsum(mass)[:-1]  # the weight below each cut between two bins
    low_sum = np.cumsum(mass * centres)[:-1]
    total = float((mass * centres).sum())
    with np.errstate(divide="ignore", invalid="ignore"):
        gap = low_sum / low - (total - low_sum) / (1.0 - low)
        spread = low * (1.0 - low) * gap**2  # the between-class variance (Otsu)
    if not np.isfinite(spread).any():
        return None
    below = logs < edges[int(np.nanargmax(spread)) + 1]
    centre_lower, spread_lower = _median_and_spread(logs[below], weights[below])
    centre_upper, spread_upper = _median_and_spread(logs[~below], weights[~below])
    pooled = np.sqrt(0.5 * (spread_lower**2 + spread_upper**2))
    if centre_upper - centre_lower < SEPARATION * pooled:
        return None
    split = 0.5 * (centre_lower + centre_upper)  # halfway in ratio between the two materials
    grass_below = np.mean(np.log(np.maximum(grass, tiny)) < split)
    structure_below = np.mean(np.log(np.maximum(structure, tiny)) < split)
    grass_side = 1.0 - grass_below if darker else grass_below
    structure_side = structure_below if darker else 1.0 - structure_below
    if grass_side < GRASS_SIDE or structure_side < STRUCTURE_SIDE:
        return None
    return float(np.exp(split))
