"""Tables, poles and rows fitted to a synthetic classified map with noise and clutter."""

from __future__ import annotations

import numpy as np
import pytest

from slam.layout.build import build_layout
from slam.layout.features import table_from_corners
from slam.layout.orientation import angle_difference_deg
from slam.layout.table_fit import TableFitOptions
from tests.slam.layout.synthetic_park import ground, synthetic_park


def _nearest(corners: list[np.ndarray], centre: np.ndarray) -> int:
    return int(np.argmin([np.linalg.norm(c.mean(axis=0) - centre) for c in corners]))


@pytest.mark.parametrize("noise", [0.0, 0.03])
def test_tables_fit_their_corners_tilt_azimuth_and_heights(noise: float) -> None:
    park = synthetic_park(noise=noise)
    layout = build_layout(park.points, park.panel, park.pole, ground)
    assert len(layout.tables) == len(park.corners)
    for table in layout.tables:
        truth = table_from_corners(
            "", 0, park.corners[_nearest(park.corners, table.centre)], ground
        )
        corner_rms = np.sqrt(np.mean(np.sum((table.corners - truth.corners) ** 2, axis=1)))
        assert corner_rms < 0.06
        assert abs(table.tilt_deg - truth.tilt_deg) < 0.5
        assert abs(angle_difference_deg(table.azimuth_deg, truth.azimuth_deg)) < 0.3
        assert abs(table.length - 12.0) < 0.1 and abs(table.width - 2.0) < 0.1
        assert abs(table.low_edge_height - truth.low_edge_height) < 0.03
        assert abs(table.high_edge_height - truth.high_edge_height) < 0.03
        assert table.quality["coverage"] > 0.85 and table.quality["plane_rms"] < noise + 0.01


def test_rows_and_ids_follow_the_park() -> None:
    park = synthetic_park(rows=2, tables=3)
    layout = build_layout(park.points, park.panel, park.pole, ground)
    assert [r.tables for r in layout.rows] == [["r0t0", "r0t1", "r0t2"], ["r1t0", "r1t1", "r1t2"]]
    for row in layout.rows:
        assert np.all(np.diff(row.points[:, 0]) > 0)  # west to east
        assert row.quality["lateral_rms"] < 0.02
    assert layout.tables[0].centre[1] < layout.tables[3].centre[1]  # row 0 south of row 1


def test_touching_tables_are_split_by_the_expected_length() -> None:
    park = synthetic_park(rows=1, tables=3, gap=0.0, noise=0.01)
    merged = build_layout(park.points, park.panel, park.pole, ground)
    assert len(merged.tables) == 1  # one patch: nothing tells the tables apart
    split = build_layout(
        park.points, park.panel, park.pole, ground, TableFitOptions(table_length=12.0)
    )
    assert len(split.tables) == 3
    for table in split.tables:
        truth = park.corners[_nearest(park.corners, table.centre)]
        assert np.sqrt(np.mean(np.sum((table.corners - truth) ** 2, axis=1))) < 0.08


def test_a_table_without_support_is_not_invented() -> None:
    park = synthetic_park(rows=2, tables=3, skip=(0, 1))
    layout = build_layout(park.points, park.panel, park.pole, ground)
    assert len(layout.tables) == 5
    hidden = park.corners[1].mean(axis=0)
    assert min(np.linalg.norm(t.centre[:2] - hidden[:2]) for t in layout.tables) > 4.0


def test_poles_are_found_with_their_foot_height_and_table() -> None:
    park = synthetic_park(noise=0.02)
    layout = build_layout(park.points, park.panel, park.pole, ground)
    feet = np.array(park.feet)
    assert len(layout.poles) == len(feet)
    tables = {t.id: t for t in layout.tables}
    for pole in layout.poles:
        k = int(np.argmin(np.linalg.norm(feet[:, :2] - pole.foot[:2], axis=1)))
        assert np.linalg.norm(feet[k, :2] - pole.foot[:2]) < 0.03
        assert pole.foot[2] == pytest.approx(ground(pole.foot[0], pole.foot[1]))  # on the ground
        assert abs(pole.height - park.heights[k]) < 0.05
        corners = tables[pole.table].corners
        assert corners[:, 0].min() < pole.foot[0] < corners[:, 0].max()
    assert len({p.id for p in layout.poles}) == len(layout.poles)


def test_clutter_alone_makes_no_layout() -> None:
    rng = np.random.default_rng(3)
    points = np.c_[rng.uniform(0, 30, (3000, 2)), rng.uniform(0, 1.5, 3000)]
    labels = rng.random(3000) < 0.5
    layout = build_layout(points, labels, ~labels, ground)
    assert layout.tables == [] and layout.poles == [] and layout.rows == []


def test_poles_under_no_table_stand_among_others_and_a_lone_post_is_dropped() -> None:
    park = synthetic_park(rows=1, tables=3, skip=(0, 1))  # the middle table's panel unseen
    post = np.c_[np.full(8, 60.0), np.full(8, 5.0), np.linspace(0.3, 1.2, 8)]
    points = np.vstack([park.points, post])
    pole = np.r_[park.pole, np.ones(len(post), bool)]
    layout = build_layout(points, np.r_[park.panel, np.zeros(len(post), bool)], pole, ground)
    assert len(layout.tables) == 2
    assert len(layout.poles) == len(park.feet)  # the post alone is a fence's, not a table's
    unseen = [p for p in layout.poles if p.table is None]
    assert len(unseen) == 8
    assert all(12.6 < p.foot[0] < 24.6 for p in unseen)


def test_a_pole_seen_only_below_its_table_gets_its_top_under_the_table() -> None:
    park = synthetic_park(rows=1, tables=1, noise=0.01)
    feet = np.array(park.feet)
    hidden = np.linalg.norm(park.points[:, :2] - feet[0, :2], axis=1) < 0.1
    cut = park.pole & hidden & (park.points[:, 2] > feet[0, 2] + 0.75)
    keep = ~cut
    layout = build_layout(park.points[keep], park.panel[keep], park.pole[keep], ground)
    first = min(layout.poles, key=lambda p: np.linalg.norm(p.foot[:2] - feet[0, :2]))
    assert first.quality["top_seen"] == 0.0
    assert abs(first.height - park.heights[0]) < 0.05
    assert sum(p.quality["top_seen"] for p in layout.poles) == len(feet) - 1
