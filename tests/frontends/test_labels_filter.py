"""The oracle filter drops exactly the points the simulator labelled with the given classes."""

from __future__ import annotations

from dataclasses import replace
from functools import cache
from pathlib import Path

import numpy as np
import pytest

from frontends.base import subset_scan
from frontends.chain import chain_from_names
from frontends.class_labels import simulator_labels
from frontends.registry import get_filter
from slam.errors import SlamError
from slam.io import Scan, open_source
from tests.frontends.test_cli_filters import short_row


@pytest.fixture(scope="module")
def high_row(tmp_path_factory: pytest.TempPathFactory) -> Path:
    return short_row(tmp_path_factory, "high", 3.0)


def scans(bag: Path, every: int = 7) -> list[Scan]:
    with open_source([bag]) as source:
        return [s for k, s in enumerate(source.records(["scan"])) if k % every == 0]


labels_table = cache(simulator_labels)


def classes_of(scan: Scan, labels: Path) -> np.ndarray:
    """The simulated class of each of the scan's points, read from labels.npz directly."""
    table, _, stamps = labels_table(labels)
    return table[int(np.argmin(np.abs(stamps - scan.stamp)))][scan.source_index]


def test_labels_drop_exactly_the_named_classes(high_row: Path) -> None:
    labels = high_row.parent / "labels.npz"
    names = labels_table(labels)[1]
    oracle = get_filter("labels", {"file": str(labels), "drop": ["ground", "vegetation"]})
    for scan in scans(high_row):
        classes = classes_of(scan, labels)
        keep = oracle(scan)
        dropped = np.isin(classes, [names.index("ground"), names.index("vegetation")])
        assert dropped.any() and (~dropped).any()  # the scene has both
        np.testing.assert_array_equal(keep, ~dropped)


def test_labels_follow_the_points_through_a_chain(high_row: Path, tmp_path: Path) -> None:
    """After a crop the scan holds fewer points; the labels still belong to the right ones."""
    labels = high_row.parent / "labels.npz"
    preset = tmp_path / "oracle.yaml"
    preset.write_text(
        f"filters:\n  - name: crop\n    max_range: 8.0\n"
        f"  - name: labels\n    file: {labels}\n    drop: [ground]\n"
    )
    chain = chain_from_names([str(preset)])
    ground = labels_table(labels)[1].index("ground")
    for scan in scans(high_row):
        kept = subset_scan(scan, chain(scan))
        assert np.linalg.norm(kept.points, axis=1).max() <= 8.0
        assert not (classes_of(kept, labels) == ground).any()
        near = np.linalg.norm(scan.points, axis=1) <= 8.0
        assert len(kept) == int((near & (classes_of(scan, labels) != ground)).sum())


def test_labels_name_what_is_wrong(high_row: Path) -> None:
    labels = high_row.parent / "labels.npz"
    with pytest.raises(SlamError, match=r"no class grass \(classes: none, ground, vegetation"):
        get_filter("labels", {"file": str(labels), "drop": ["grass"]})
    with pytest.raises(SlamError, match="not a simulator labels.npz"):
        get_filter("labels", {"file": str(high_row.parent / "missing.npz"), "drop": ["ground"]})
    oracle = get_filter("labels", {"file": str(labels), "drop": ["ground"]})
    scan = scans(high_row)[0]
    with pytest.raises(SlamError, match="no labels for the scan at"):
        oracle(replace(scan, stamp=scan.stamp + 0.05))
    with pytest.raises(SlamError, match="source_index"):
        oracle(replace(scan, source_index=None))
