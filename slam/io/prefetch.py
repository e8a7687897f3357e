"""Iterate ahead on a thread: the next items are read (deserialized, decoded) while the caller
works on the last one, on another core where compiled code or I/O lets go of the GIL."""

from __future__ import annotations

import queue
import threading
from collections.abc import Iterable, Iterator
from contextlib import suppress
from dataclasses import dataclass
from types import TracebackType
from typing import Generic, TypeVar

T = TypeVar("T")


@dataclass
class _Failed:
    error: BaseException


_END = object()  # the items are exhausted


class Prefetch(Generic[T]):
    """`items` in their order, read at most `ahead` items ahead by one worker thread. What the
    reading raises is raised to the caller where it meets it. Leaving the `with` block (at the
    end, on a break or an exception) stops the reader and waits for it, so the source it reads
    may be closed right after."""

    def __init__(self, items: Iterable[T], ahead: int) -> None:
        self._items = items
        self._slots: queue.Queue[object] = queue.Queue(ahead)
        self._stop = threading.Event()
        # a daemon, so that even a caller that never leaves the block cannot hold the exit up
        self._thread = threading.Thread(target=self._read, name="slam-prefetch", daemon=True)

    def _read(self) -> None:
        try:
            for item in self._items:
                self._slots.put(item)
                if self._stop.is_set():
                    break
            else:
                self._slots.put(_END)
        except BaseException as exc:  # handed to the caller, whatever it is
            self._slots.put(_Failed(exc))
        finally:
            close = getattr(self._items, "close", None)
            if close is not None:  # a generator's clean-up runs here, on its own thread
                close()

    def __enter__(self) -> Prefetch[T]:
        self._thread.start()
        return self

    def __iter__(self) -> Iterator[T]:
        while True:
            item = self._slots.get()
            if item is _END:
                return
            if isinstance(item, _Failed):
                raise item.error
            yield item  # type: ignore[misc]

    def __exit__(
        self,
        kind: type[BaseException] | None,
        error: BaseException | None,
        trace: TracebackType | None,
    ) -> None:
        self._stop.set()
        while self._thread.is_alive():  # room in the queue, so that a waiting reader sees the stop
            with suppress(queue.Empty):
                self._slots.get(timeout=0.01)
        self._thread.join()
