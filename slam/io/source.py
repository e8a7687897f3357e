"""What every data source offers: its topics, and its records as one stream in stamp order."""

from __future__ import annotations

import heapq
import itertools
from collections.abc import Iterable, Iterator
from dataclasses import dataclass, field
from pathlib import Path
from typing import Literal, Protocol, TypeVar

from slam.io.records import Record

RecordKind = Literal["scan", "imu", "gnss"]
ALL_KINDS: tuple[RecordKind, ...] = ("scan", "imu", "gnss")


@dataclass(frozen=True)
class TopicInfo:
    """A topic (or a KITTI stream) with its message type and message count."""

    name: str
    msgtype: str
    count: int


@dataclass
class StreamStats:
    """What happened while streaming, so that nothing is lost silently."""

    yielded: dict[str, int] = field(default_factory=dict)
    late: int = 0  # records whose stamp came after the reorder window had passed it
    bad_time_scans: int = 0  # scans after the first whose per-point times fit no unit: skipped

    def count(self, kind: str) -> None:
        self.yielded[kind] = self.yielded.get(kind, 0) + 1


class Source(Protocol):
    """A bag or a KITTI folder, opened as a context manager."""

    path: Path
    format: str
    stats: StreamStats

    def topics(self) -> list[TopicInfo]: ...

    def duration(self) -> float: ...

    def records(self, kinds: Iterable[RecordKind] = ALL_KINDS) -> Iterator[Record]: ...

    def __enter__(self) -> Source: ...

    def __exit__(self, *exc: object) -> None: ...


T = TypeVar("T")


def reorder_by_stamp(
    items: Iterable[tuple[str, float, T]],
    window: float,
    stats: StreamStats,
    streams: Iterable[str] = (),
    jitter: float = 0.05,
) -> Iterator[T]:
    """Put (stream, stamp, item) triples that arrive in record-time order into stamp order.

    An item is released as soon as every stream in `streams` has delivered an item stamped more
    than `jitter` seconds after it (each stream is taken to be in order within `jitter`), and at
    the latest once one `window` seconds newer has arrived. So an in-order stream holds one item,
    and streams recorded with different latencies (a sweep recorded after it ends, an IMU at once)
    merge correctly. An item that arrives after the stamps around it were released is still
    yielded (never dropped) and counted in `stats.late`.
    """
    heap: list[tuple[float, int, T]] = []
    order = itertools.count()
    released = float("-inf")
    newest = dict.fromkeys(streams, float("-inf"))
    for stream, stamp, item in items:
        if stamp < released:
            stats.late += 1
            yield item
            continue
        newest[stream] = max(newest.get(stream, float("-inf")), stamp)
        heapq.heappush(heap, (stamp, next(order), item))
        passed = min(newest.values()) - jitter
        latest = max(newest.values())
        while heap and (heap[0][0] < passed or heap[0][0] <= latest - window):
            released = heap[0][0]
            yield heapq.heappop(heap)[2]
    while heap:
        yield heapq.heappop(heap)[2]
