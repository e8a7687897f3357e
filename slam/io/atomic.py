"""Write-then-rename, so that no partial output is ever passed off as complete."""

from __future__ import annotations

import os
import shutil
from collections.abc import Iterator
from contextlib import contextmanager
from pathlib import Path


@contextmanager
def atomic_path(final: Path) -> Iterator[Path]:
    """Yield a path with `final`'s name inside a hidden sibling folder; on success move it to
    `final` (a file or a folder) in one rename, on failure remove it."""
    final = Path(final)
    final.parent.mkdir(parents=True, exist_ok=True)
    staging = final.parent / f".{final.name}.partial-{os.getpid()}"
    remove_path(staging)
    staging.mkdir()
    try:
        tmp = staging / final.name
        yield tmp
        if not tmp.exists():
            raise FileNotFoundError(f"{tmp} was not written")
        remove_path(final)
        os.replace(tmp, final)
    finally:
        remove_path(staging)


def remove_path(path: Path) -> None:
    """Remove a file, link or folder if it exists."""
    if path.is_dir() and not path.is_symlink():
        shutil.rmtree(path)
    elif path.exists() or path.is_symlink():
        path.unlink()
