"""What every command shares: one-line errors with exit code 2, options, consoles."""

from __future__ import annotations

import functools
import signal
import sys
import warnings
from collections.abc import Callable, Iterator
from contextlib import AbstractContextManager, contextmanager
from pathlib import Path
from typing import Annotated, Any, TypeVar

import typer
from rich.console import Console
from rich.markup import escape

from slam.config import ConfigDeprecation
from slam.errors import SlamError, is_interrupt, signal_handlers
from slam.io.output_folder import interrupt_message, reset_events

console = Console()
err_console = Console(stderr=True)
EXIT_BAD_INPUT = 2

F = TypeVar("F", bound=Callable[..., Any])


class _State:
    debug = False
    depth = 0  # commands running: the demo calls others, and only the outermost reports
    interrupted = False  # a Ctrl-C (or a stop) arrived, even where its exception was swallowed


state = _State()


def _raise_interrupt(signum: int, frame: object) -> None:
    """Noted before raised: a signal that lands in a callback from compiled code (numba's
    compiler calls back into Python) raises there, and the caller ignores the exception."""
    state.interrupted = True
    raise KeyboardInterrupt


def raise_if_interrupted() -> None:
    """Raise the Ctrl-C that a compiled function's callback swallowed."""
    if state.interrupted:
        raise KeyboardInterrupt


STOPS = (signal.SIGTERM, signal.SIGHUP)  # a kill or a scheduler's stop; a closed terminal


def _stops_as_ctrl_c() -> AbstractContextManager[None]:
    """A SIGTERM or SIGHUP unwinds as a Ctrl-C does, so that no half-written output or
    held-aside previous result is left behind, and each of them and a Ctrl-C is noted before it
    is raised (set by the outermost command only)."""
    signals = (signal.SIGINT, *STOPS) if state.depth == 1 else ()
    return signal_handlers(signals, _raise_interrupt)


@contextmanager
def _swallowed_ctrl_c_quiet() -> Iterator[None]:
    """A Ctrl-C that a compiled caller ignored is not printed as an "Exception ignored"
    traceback: it is noted, and the command stops at its next progress update."""
    shown_by_python = sys.unraisablehook

    def hook(unraisable: Any) -> None:
        if isinstance(unraisable.exc_value, KeyboardInterrupt):
            state.interrupted = True
        else:
            shown_by_python(unraisable)

    sys.unraisablehook = hook
    try:
        yield
    finally:
        sys.unraisablehook = shown_by_python


@contextmanager
def _config_warnings_as_lines() -> Iterator[None]:
    """An old config key name is one `warning:` line on stderr, like the run's other warnings;
    any other Python warning is shown as Python shows it."""
    shown_by_python = warnings.showwarning

    def show(message: Warning | str, category: type[Warning], *args: Any, **kwargs: Any) -> None:
        if issubclass(category, ConfigDeprecation):
            err_console.print(
                f"[yellow]warning:[/] {escape(str(message))}", highlight=False, soft_wrap=True
            )
        else:
            shown_by_python(message, category, *args, **kwargs)

    with warnings.catch_warnings():
        warnings.showwarning = show
        yield


def reports_errors(func: F) -> F:
    """Turn a `SlamError` into one line on stderr and exit code 2 (a traceback with --debug), and
    a Ctrl-C into one line saying what the outputs hold, exit code 130."""

    @functools.wraps(func)
    def wrapper(*args: Any, **kwargs: Any) -> Any:
        if state.depth == 0:
            reset_events()
            state.interrupted = False
        state.depth += 1
        try:
            with _stops_as_ctrl_c(), _swallowed_ctrl_c_quiet(), _config_warnings_as_lines():
                return func(*args, **kwargs)
        except SlamError as exc:
            if state.debug or state.depth > 1:
                raise
            err_console.print(f"[bold red]error:[/] {exc}", highlight=False, soft_wrap=True)
            raise typer.Exit(EXIT_BAD_INPUT) from None
        except BaseException as exc:
            if state.depth > 1 or not is_interrupt(exc):
                raise
            err_console.print(
                f"[yellow]interrupted[/]: {interrupt_message()}", highlight=False, soft_wrap=True
            )
            # Python 3.11 notes a KeyboardInterrupt that left an exec() (dataclasses build their
            # methods so, at import) and would end by SIGINT instead; an exec that ends clears it
            exec("")
            raise typer.Exit(130) from None
        finally:
            state.depth -= 1

    return wrapper  # type: ignore[return-value]


ForceOption = Annotated[
    bool,
    typer.Option("--force", help="Replace an output that holds other files (never an input)."),
]
ConfigOption = Annotated[
    Path | None, typer.Option("--config", "-c", help="YAML config file (see configs/).")
]
ScanTopicOption = Annotated[
    str | None,
    typer.Option("--scan-topic", help="PointCloud2 or LaserScan topic (default: found by type)."),
]
ImuTopicOption = Annotated[
    str | None, typer.Option("--imu-topic", help="Imu topic (default: found by type).")
]
GnssTopicOption = Annotated[
    str | None, typer.Option("--gnss-topic", help="NavSatFix topic (default: found by type).")
]
