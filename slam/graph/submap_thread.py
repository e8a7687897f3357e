"""The submaps built on a worker thread: registering the next scan does not wait for them (their
compiled parts let go of the GIL, so the two share the cores)."""

from __future__ import annotations

from collections import deque
from concurrent.futures import Future, ThreadPoolExecutor
from types import TracebackType

import numpy as np

from slam.graph.submaps import Submap, SubmapBuilder

AHEAD = 4  # scans handed over and not yet built: what waits stays a few scans' points


class SubmapThread:
    """`builder` fed in order by one worker thread. `add` returns at once unless AHEAD scans
    still wait; an error of the builder is raised by a later `add` or by `finish`. Leaving the
    `with` block stops the worker (what waits is dropped)."""

    def __init__(self, builder: SubmapBuilder) -> None:
        self.builder = builder
        self._worker = ThreadPoolExecutor(max_workers=1, thread_name_prefix="slam-submaps")
        self._pending: deque[Future[None]] = deque()

    def add(
        self, index: int, pose: np.ndarray, points: np.ndarray, intensity: np.ndarray | None
    ) -> None:
        while self._pending and (self._pending[0].done() or len(self._pending) >= AHEAD):
            self._pending.popleft().result()
        self._pending.append(self._worker.submit(self.builder.add, index, pose, points, intensity))

    def finish(self) -> list[Submap]:
        while self._pending:
            self._pending.popleft().result()
        return self.builder.finish()

    def __enter__(self) -> SubmapThread:
        return self

    def __exit__(
        self,
        kind: type[BaseException] | None,
        error: BaseException | None,
        trace: TracebackType | None,
    ) -> None:
        self._worker.shutdown(wait=True, cancel_futures=True)
