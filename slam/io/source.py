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
    items: Iterable[tuple[float, T]], window: float, stats: StreamStats
) -> Iterator[T]:
    """Put (stamp, item) pairs that arrive in record-time order into stamp order.

    An item is held until one `window` seconds newer has arrived. One that arrives after the stamps
    around it were released is still yielded (never dropped) and counted in `stats.late`.
    """
    heap: list[tuple[float, int, T]] = []
    order = itertools.count()
    released = float("-inf")
    for stamp, item in items:
        if stamp < released:
            stats.late += 1
            yield item
            continue
        heapq.heappush(heap, (stamp, next(order), item))
        while heap and heap[0][0] <= stamp - window:
            released = heap[0][0]
            yield heapq.heappop(heap)[2]
    while heap:
        yield heapq.heappop(heap)[2]
