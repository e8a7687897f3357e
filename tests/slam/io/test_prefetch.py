"""Reading ahead on a thread: the items in order, the reader's error where the caller meets it,
a bounded lead, and no thread left once the block is left, however it is left."""

from __future__ import annotations

import threading
from collections.abc import Iterator
from contextlib import nullcontext

import pytest

from slam.io.prefetch import Prefetch


def counting(pulled: list[int], closed: list[bool], fail_at: int | None = None) -> Iterator[int]:
    try:
        for i in range(100):
            if i == fail_at:
                raise ValueError(f"item {i} is unreadable")
            pulled.append(i)
            yield i
    finally:
        closed.append(True)


def test_the_items_in_order_and_the_thread_gone() -> None:
    threads = threading.active_count()
    with Prefetch(iter(range(50)), 3) as ahead:
        assert list(ahead) == list(range(50))
    assert threading.active_count() == threads


def test_the_readers_error_is_raised_to_the_caller_after_the_items_before_it() -> None:
    threads = threading.active_count()
    pulled: list[int] = []
    closed: list[bool] = []
    seen = []
    with pytest.raises(ValueError, match="^item 5 is unreadable$"):
        with Prefetch(counting(pulled, closed, fail_at=5), 2) as ahead:
            seen.extend(ahead)
    assert seen == [0, 1, 2, 3, 4]
    assert threading.active_count() == threads


@pytest.mark.parametrize("leave", ["break", "raise"])
def test_leaving_early_stops_the_reader_a_few_items_on_and_closes_its_items(leave: str) -> None:
    threads = threading.active_count()
    pulled: list[int] = []
    closed: list[bool] = []
    with pytest.raises(KeyboardInterrupt) if leave == "raise" else nullcontext():
        with Prefetch(counting(pulled, closed), 3) as ahead:
            for item in ahead:
                if item == 10:
                    if leave == "raise":
                        raise KeyboardInterrupt
                    break
    assert threading.active_count() == threads
    assert closed == [True]  # the generator's clean-up ran
    assert 10 < len(pulled) <= 11 + 3 + 1  # the queue's 3, and one the reader held
