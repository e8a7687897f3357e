from __future__ import annotations

import numpy as np

from slam.export import classes as cls
from slam.export.segment import SegmentConfig, classify, segment
from slam.export.synthetic import SyntheticMap


def test_classes_of_a_synthetic_park(park: SyntheticMap) -> None:
    classes = classify(park.points, park.intensity)
    assert classes.dtype == np.uint8

    def share(truth: int, found: int | tuple[int, ...]) -> float:
        return float(np.isin(classes[park.truth == truth], found).mean())

    assert share(cls.GROUND, cls.GROUND) > 0.99
    assert share(cls.PANEL, cls.PANEL) > 0.98
    assert share(cls.POLE, cls.POLE) > 0.9
    assert share(cls.LOW_VEGETATION, cls.LOW_VEGETATION) > 0.9
    assert share(cls.MEDIUM_VEGETATION, cls.MEDIUM_VEGETATION) > 0.95
    # no vegetation or ground point is taken for structure
    grows = np.isin(park.truth, (*cls.VEGETATION, cls.GROUND))
    assert np.isin(classes[grows], (cls.PANEL, cls.POLE)).mean() < 0.002


def test_ground_model_follows_the_slope_across_tiles(park: SyntheticMap) -> None:
    result = segment(park.points, config=SegmentConfig(tile=10.0, margin=3.0))
    x, y = np.meshgrid(np.linspace(1, 28, 30), np.linspace(1, 18, 20))
    error = result.ground.at(x, y) - park.ground_at(x, y)
    assert np.sqrt(np.mean(error**2)) < 0.02
    assert np.isnan(result.ground.at(np.array([-50.0]), np.array([0.0])))[0]
    inside = np.all(park.points[:, :2] > 0.5, axis=1)  # at the edge no ground is under grass
    grass = (park.truth == cls.MEDIUM_VEGETATION) & inside
    truth_height = park.points[grass, 2] - park.ground_at(park.points[grass, 0], 0)
    assert np.abs(result.height[grass] - truth_height).max() < 0.1


def test_points_below_the_ground_are_unclassified(park: SyntheticMap) -> None:
    hole = np.array([[20.0, 2.0, park.slope * 20.0 - 1.0]])
    classes = classify(np.concatenate([park.points, hole]))
    assert classes[-1] == cls.UNCLASSIFIED
