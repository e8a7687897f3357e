"""A rich progress bar for long work, as a plain callback the library can call."""

from __future__ import annotations

from collections.abc import Callable, Iterator
from contextlib import contextmanager

from rich.progress import (
    BarColumn,
    MofNCompleteColumn,
    Progress,
    ProgressColumn,
    Task,
    TaskID,
    TextColumn,
    TimeElapsedColumn,
    TimeRemainingColumn,
)
from rich.text import Text

from slam.cli.common import err_console, raise_if_interrupted


class RateColumn(ProgressColumn):
    """Items per second in the task's own unit, e.g. "23.4 scans/s" (blank until rich has a
    speed estimate)."""

    def render(self, task: Task) -> Text:
        unit = task.fields.get("unit", "")
        return Text("" if task.speed is None else f"{task.speed:.1f} {unit}/s")


@contextmanager
def progress_bars() -> Iterator[Callable[[str, str], Callable[[int, int], None]]]:
    """Yields `bar(description, unit)`, which returns an `update(done, total)` callback; a bar
    appears on its first update, so a stage that never runs (no loop candidates) shows none.
    Drawn on stderr so that stdout stays clean for scripts; one live display for all stages."""
    columns = (
        TextColumn("[bold]{task.description}"),
        BarColumn(),
        MofNCompleteColumn(),
        TextColumn("{task.fields[unit]}"),
        RateColumn(),
        TimeElapsedColumn(),
        TimeRemainingColumn(),
    )
    with Progress(*columns, console=err_console, transient=False) as progress:

        def bar(description: str, unit: str = "scans") -> Callable[[int, int], None]:
            task: list[TaskID] = []

            def update(done: int, total: int) -> None:
                raise_if_interrupted()
                if not task:
                    task.append(progress.add_task(description, total=None, unit=unit))
                progress.update(task[0], completed=done, total=total)

            return update

        yield bar


@contextmanager
def progress_bar(description: str, unit: str = "scans") -> Iterator[Callable[[int, int], None]]:
    """Yields `update(done, total)` for one bar."""
    with progress_bars() as bar:
        yield bar(description, unit)
