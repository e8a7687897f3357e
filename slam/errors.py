"""The one exception type that the command line reports as a single line with exit code 2, and
what a Ctrl-C is."""

from __future__ import annotations

import signal
import threading
from collections.abc import Iterator, Sequence
from contextlib import AbstractContextManager, contextmanager
from typing import Any


class SlamError(Exception):
    """Bad input or a failed precondition, phrased for the user: names the file, topic or field."""


def is_interrupt(exc: BaseException) -> bool:
    """A Ctrl-C, also where a compiled function turned it into another error (numba raises a
    SystemError whose cause is the KeyboardInterrupt)."""
    seen: set[int] = set()
    current: BaseException | None = exc
    while current is not None and id(current) not in seen:
        if isinstance(current, KeyboardInterrupt):
            return True
        seen.add(id(current))
        # the context of `raise ... from None` is suppressed: an exit the handler chose, not a
        # Ctrl-C still on its way
        hidden = current.__suppress_context__ and current.__cause__ is None
        current = current.__cause__ or (None if hidden else current.__context__)
    return False


def ignore_ctrl_c() -> None:
    """In a worker process: leave SIGINT to the command, which stops its workers itself."""
    signal.signal(signal.SIGINT, signal.SIG_IGN)


@contextmanager
def signal_handlers(signals: Sequence[int], handler: Any) -> Iterator[None]:
    """`handler` for `signals` inside, the previous handlers restored after. Off the main thread
    it does nothing: only the main thread may set handlers, and only it runs Python's."""
    if threading.current_thread() is not threading.main_thread():
        yield
        return
    previous = [signal.signal(s, handler) for s in signals]
    try:
        yield
    finally:
        for s, before in zip(signals, previous, strict=True):
            signal.signal(s, before if before is not None else signal.SIG_DFL)


def workers_deaf_to_ctrl_c() -> AbstractContextManager[None]:
    """Start worker processes inside: they inherit SIGINT ignored, from their first instant. A
    Ctrl-C at the terminal reaches the whole process group, and a worker that took it would
    print its own traceback; this way only the command hears it, and stops its workers. Keep it
    short: a Ctrl-C inside is lost (one can only ignore a signal for a child, not hold it)."""
    return signal_handlers((signal.SIGINT,), signal.SIG_IGN)
