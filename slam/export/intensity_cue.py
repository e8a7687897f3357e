"""Intensity thresholds judged from a tile's own points, not from one sensor's scale.

A LiDAR's intensity is a sensor's own number: a calibrated reflectivity on some, a signal
strength that falls with range on others, scaled 0-255, 0-65535 or 0-1, or missing. What holds
across sensors is the order of the materials seen side by side: panel glass reflects the beam
away and returns little, grass returns a diffuse share, galvanised steel more. So a threshold is
set between two samples of one tile that the geometry picks out (flat tilted sheets against the
other points above the ground; columns standing alone against the points around them), at the
geometric mean of their medians (kept between the two bulks): halfway in ratio, so a sensor's scale factor cancels, and a
range falloff does too where both samples lie at like ranges, as within a tile they do. The cue
counts only where it separates the samples: the darker sample's upper decile lies below the
brighter one's lower decile. Where it does not, the caller goes by geometry alone.
"""

from __future__ import annotations

import numpy as np

MIN_SAMPLE = 10  # points in each sample at least


def split_between(darker: np.ndarray, brighter: np.ndarray) -> float | None:
    """The intensity between the samples `darker` and `brighter` (1-D), or None where they
    are too small or their bulks overlap (the cue does not tell them apart)."""
    if darker.size < MIN_SAMPLE or brighter.size < MIN_SAMPLE:
        return None
    top, bottom = float(np.percentile(darker, 90)), float(np.percentile(brighter, 10))
    if top >= bottom:
        return None
    middle = np.sqrt(max(float(np.median(darker)), 0.0) * float(np.median(brighter)))
    return float(np.clip(middle, top, bottom))
