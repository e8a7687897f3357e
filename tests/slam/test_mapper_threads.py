"""The mapper's pass reads ahead and builds the submaps on worker threads: an error raised on
either thread, or in the filters, reaches the caller as itself and leaves no thread behind, and
`max_scans` stops the reading where the pass stops."""

from __future__ import annotations

import threading
from collections.abc import Iterator

import numpy as np
import pytest

from slam.config import SlamConfig
from slam.errors import SlamError
from slam.graph.submaps import SubmapBuilder
from slam.io.records import Scan
from slam.mapper import Mapper
from tests.slam.odometry.test_gaussian_map import box_scene
from tests.slam.test_mapper_stream import ListSource

FAILING = 5  # the scan whose reading, filtering or submap building fails


class PulledSource(ListSource):
    """The scans one by one, noting how many were read and whether the reading was closed."""

    def __init__(self, scans: list[Scan], fail_at: int | None = None) -> None:
        super().__init__(scans)
        self.fail_at = fail_at
        self.pulled = 0
        self.closed = False

    def records(self, kinds):  # noqa: ANN001, ANN201 - the Source protocol
        try:
            for i, scan in enumerate(self.scans):
                if i == self.fail_at:
                    raise SlamError(f"synthetic: scan {i} is corrupt")
                self.pulled += 1
                yield scan
        finally:
            self.closed = True


def drive(count: int = 12) -> list[Scan]:
    world = box_scene()
    return [Scan(100.0 + 0.1 * i, world - [0.1 * i, 0.0, 0.0]) for i in range(count)]


def config() -> SlamConfig:
    config = SlamConfig()
    config.gnss.enabled = False
    return config


def failing_filter(scans: Iterator[int]):  # noqa: ANN201 - a filter chain's call
    def chain(scan: Scan) -> np.ndarray:
        if next(scans) == FAILING:
            raise RuntimeError(f"filter failed on scan {FAILING}")
        return np.ones(len(scan), bool)

    return chain


def test_an_error_while_reading_reaches_the_caller_and_no_thread_is_left() -> None:
    threads = threading.active_count()
    source = PulledSource(drive(), fail_at=FAILING)
    with pytest.raises(SlamError, match=f"^synthetic: scan {FAILING} is corrupt$"):
        Mapper(config()).run(source)
    assert source.closed
    assert threading.active_count() == threads


def test_an_error_in_the_filters_reaches_the_caller_and_no_thread_is_left() -> None:
    threads = threading.active_count()
    source = PulledSource(drive())
    mapper = Mapper(config(), chain=failing_filter(iter(range(100))))  # type: ignore[arg-type]
    with pytest.raises(RuntimeError, match=f"^filter failed on scan {FAILING}$"):
        mapper.run(source)
    assert source.closed
    assert threading.active_count() == threads


def test_an_error_building_the_submaps_reaches_the_caller_and_no_thread_is_left(
    monkeypatch: pytest.MonkeyPatch,
) -> None:
    built = SubmapBuilder.add

    def add(self: SubmapBuilder, index: int, *args: object) -> None:
        if index == FAILING:
            raise RuntimeError(f"submap failed on scan {index}")
        built(self, index, *args)  # type: ignore[arg-type]

    monkeypatch.setattr(SubmapBuilder, "add", add)
    threads = threading.active_count()
    source = PulledSource(drive(20))
    with pytest.raises(RuntimeError, match=f"^submap failed on scan {FAILING}$"):
        Mapper(config()).run(source)
    assert source.closed
    assert threading.active_count() == threads


def test_max_scans_stops_the_reading_at_the_scan_after_the_last() -> None:
    threads = threading.active_count()
    settings = config()
    settings.input.max_scans = 6
    source = PulledSource(drive(30))
    result = Mapper(settings).run(source)
    assert result.counts["nodes"] == 6
    assert source.pulled == 7  # the one that told the pass to stop, and no more
    assert source.closed
    assert threading.active_count() == threads
