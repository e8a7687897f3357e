"""A bad input met by a study task, handed on as a value rather than raised.

Raised on a Dask worker, a `SlamError` has the worker log "Compute Failed" and a traceback on the
study's console, for what is the user's input and not a bug. Returned as a `TaskError`, it passes
through the tasks that depend on it and becomes its cells' one-line error.
"""

from __future__ import annotations

import functools
from collections.abc import Callable
from dataclasses import dataclass
from typing import ParamSpec, TypeVar

from slam.errors import SlamError

P = ParamSpec("P")
R = TypeVar("R")


@dataclass(frozen=True)
class TaskError:
    message: str


def hands_on_errors(task: Callable[P, R]) -> Callable[P, R | TaskError]:
    """The task, returning its `SlamError` as a `TaskError`, and returning at once the first
    `TaskError` among its arguments (what an earlier task met)."""

    @functools.wraps(task)
    def wrapper(*args: P.args, **kwargs: P.kwargs) -> R | TaskError:
        earlier = next((a for a in (*args, *kwargs.values()) if isinstance(a, TaskError)), None)
        if earlier is not None:
            return earlier
        try:
            return task(*args, **kwargs)
        except SlamError as exc:
            return TaskError(str(exc))

    return wrapper
