"""What every data source offers: its topics, and its records as one stream in stamp order."""

from __future__ import annotations

import heapq
import itertools
from collections.abc import Iterable, Iterator
from dataclasses import dataclass, field
from pathlib import Path
from typing import Literal, Protocol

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


def reorder_by_stamp(
    records: Iterable[Record], window: float, stats: StreamStats
) -> Iterator[Record]:
    """Put records that arrive in record-time order into header-stamp order.

    A record is held until one `window` seconds newer has arrived. One that arrives after the stamps
    around it were released is still yielded (never dropped) and counted in `stats.late`.
    """
    heap: list[tuple[float, int, Record]] = []
    order = itertools.count()
    released = float("-inf")
    for record in records:
        if record.stamp < released:
            stats.late += 1
            yield record
            continue
        heapq.heappush(heap, (record.stamp, next(order), record))
        while heap and heap[0][0] <= record.stamp - window:
            released = heap[0][0]
            yield heapq.heappop(heap)[2]
    while heap:
        yield heapq.heappop(heap)[2]
