"""A command's output: checked before any work, written under a hidden name, swapped in whole.

The rule for every command that writes: a path that does not exist is created; a folder that
holds a previous result of the same command (it carries a marker file) is replaced as a whole;
anything else (a folder with other files, an input, the current directory, a file where a folder
is wanted) is refused before the work starts. `force` replaces a non-empty folder (or, for a
command that writes a file, an existing file), never an input, the current directory, the home
folder or the root.
"""

from __future__ import annotations

import json
import os
import signal
from collections.abc import Iterator, Sequence
from contextlib import contextmanager
from pathlib import Path

from slam import __version__
from slam.errors import SlamError, is_interrupt, signal_handlers
from slam.io.atomic import remove_path

MARKER = ".solarslam.json"
_events: list[tuple[Path, str]] = []  # each output this process touched, and what it holds now


def interrupt_message() -> str:
    """What the outputs look like after a Ctrl-C: each one complete, or as it was before."""
    return "; ".join(text for _, text in _events) if _events else "nothing was written"


def reset_events() -> None:
    _events.clear()


def _plain(path: Path) -> Path:
    """`~` expanded and `..` folded, so that `out/..` is named as the folder it is."""
    return Path(os.path.abspath(Path(path).expanduser()))


def _is_within(path: Path, folder: Path) -> bool:
    return path == folder or folder in path.parents


def _listing(names: list[str]) -> str:
    shown = ", ".join(names[:3])
    return shown + (f" and {len(names) - 3} more" if len(names) > 3 else "")


def _marker(folder: Path) -> dict:
    """The marker of a result folder ({} where there is none, or it is unreadable)."""
    try:
        content = json.loads((folder / MARKER).read_text())
    except (OSError, ValueError):
        return {}
    return content if isinstance(content, dict) else {}


def _marker_command(folder: Path) -> str | None:
    command = _marker(folder).get("command")
    return None if command is None else str(command)


def _mark(folder: Path, command: str, files: list[str] | None = None) -> None:
    """Mark `folder` as `command`'s result; `files`: what it wrote (a study's grows: none)."""
    marker = {"command": command, "version": __version__}
    if files is not None:
        marker["files"] = files
    (folder / MARKER).write_text(json.dumps(marker) + "\n")


def _contents(folder: Path) -> list[str]:
    """Every file and folder under `folder` but its marker, as relative paths (links not
    followed)."""
    found = []
    for top, dirs, files in os.walk(folder):
        here = Path(top).relative_to(folder)
        found += [(here / name).as_posix() for name in dirs + files]
    return sorted(set(found) - {MARKER})


def _added(folder: Path) -> list[str]:
    """What the user put into a previous result: the paths its marker does not list (a study's
    marker lists none, for a study only grows)."""
    written = _marker(folder).get("files")
    if not isinstance(written, list):
        return []
    return [p for p in _contents(folder) if p not in set(written)]


def check_output(
    final: Path,
    command: str,
    inputs: Sequence[Path] = (),
    force: bool = False,
    kind: str = "folder",
    forceable: bool = True,
) -> None:
    """Refuse, with one line naming the path, every output that would lose a file the user had
    or that cannot be written. A command calls it before its work when it writes its output
    only at the end; `output` calls it on entry. `forceable`: the command has a --force to offer
    in the message."""
    final = _plain(final)
    where = final.resolve()
    for given in inputs:
        source = Path(given).expanduser().resolve()
        if _is_within(source, where):
            what = "is" if source == where else "holds"
            raise SlamError(f"{final} {what} the input {given}: choose another output")
    protected = {Path.cwd().resolve(): "the current directory", Path.home().resolve(): "home"}
    for folder, name in protected.items():
        if _is_within(folder, where):
            raise SlamError(f"{final} is {name} or above it: choose a new folder for the output")
    if where == Path(where.anchor):
        raise SlamError(f"{final} is the file system's root: choose a new folder for the output")
    if not final.exists() and not final.is_symlink():
        _check_writable(final)
        return
    _check_writable(final)
    if not final.exists():
        raise SlamError(
            f"{final} is a link to nothing ({os.readlink(final)}): choose another output"
        )
    if kind == "folder":
        if not final.is_dir():
            raise SlamError(f"{final} is a file, a folder is wanted: choose another output")
        other = _marker_command(final)
        added = _added(final) if other == command else []
        if not any(final.iterdir()) or force or (other == command and not added):
            return
        if added:
            held = f"files its `slam {command}` result did not write ({_listing(added)})"
        else:
            held = (
                f"a `slam {other}` result"
                if other
                else f"other files ({_listing(sorted(p.name for p in final.iterdir()))})"
            )
        offer = ", or --force to replace it as a whole" if forceable else ""
        raise SlamError(f"{final} holds {held}: choose a new folder{offer}")
    if final.is_dir() and _marker_command(final) == command:
        return  # a ROS2 bag folder this command wrote
    if not force:
        raise SlamError(f"{final} exists: choose another output, or --force to replace it")


def _check_writable(final: Path) -> None:
    """The nearest existing folder above `final` must be one this process can write in."""
    above = final.parent
    while not above.exists() and above != above.parent:
        above = above.parent
    if not above.is_dir():
        raise SlamError(f"{final}: cannot write there ({above} is a file, not a folder)")
    if not os.access(above, os.W_OK | os.X_OK):
        raise SlamError(f"{final}: cannot write there ({above} is not writable)")


def _clear_stale(final: Path) -> None:
    """Remove hidden staging folders of runs that died (their process is gone)."""
    for stale in final.parent.glob(f".{final.name}.partial-*"):
        try:
            os.kill(int(stale.name.rsplit("-", 1)[1]), 0)
        except ProcessLookupError:
            remove_path(stale)
        except (ValueError, PermissionError):
            continue


@contextmanager
def _signals_held() -> Iterator[None]:
    """Hold SIGINT, SIGTERM and SIGHUP back for the swap, so an interrupt lands before or after it
    (any thread may receive a signal, so the handlers are swapped, not the thread's signal mask)."""
    received: list[int] = []
    with signal_handlers(
        (signal.SIGINT, signal.SIGTERM, signal.SIGHUP),
        lambda signum, frame: received.append(signum),
    ):
        yield
    for signum in dict.fromkeys(received):
        signal.raise_signal(signum)


@contextmanager
def output(
    final: Path,
    command: str,
    inputs: Sequence[Path] = (),
    force: bool = False,
    kind: str = "folder",
) -> Iterator[Path]:
    """Check `final` at once, then yield the path to write. On success the result replaces
    `final` whole, marked as this command's; on any failure or interrupt nothing of it remains
    and `final` is as it was.

    kind "folder": a created, empty folder in a hidden sibling, swapped in at the end;
    "path": the same place not created, for a writer that makes its own file or bag folder;
    "in_place": `final` itself, the previous result held aside meanwhile (for a command whose
    steps record the paths they write, such as the demo).
    """
    final = _plain(final)
    check_output(final, command, inputs, force, "path" if kind == "path" else "folder")
    if final.is_symlink():
        final = final.resolve()  # the user's link stays; what it points to is replaced
    if os.path.ismount(final):
        raise SlamError(
            f"{final} is a mount point: a result cannot be swapped in there whole; "
            "give a new folder inside it"
        )
    try:
        final.parent.mkdir(parents=True, exist_ok=True)
        _clear_stale(final)
        staging = final.parent / f".{final.name}.partial-{os.getpid()}"
        remove_path(staging)
        staging.mkdir()
    except OSError as exc:
        raise SlamError(f"{final}: cannot write there ({exc.strerror or exc})") from None
    existed = final.exists() or final.is_symlink()
    previous = staging / ".previous"
    result = final if kind == "in_place" else staging / final.name
    committed = staged_kept = False
    try:
        if kind == "in_place":
            with _signals_held():
                if existed:
                    os.replace(final, previous)
                final.mkdir()
        elif kind == "folder":
            result.mkdir()
        yield result
        if not result.exists():
            raise SlamError(f"{final}: the command wrote nothing")
        if result.is_dir():
            _mark(result, command, _contents(result))
        with _signals_held():
            if kind != "in_place":
                try:
                    _swap_in(result, final, previous)
                except OSError as exc:
                    staged_kept = True
                    raise SlamError(
                        f"{final}: the new result could not be moved in ({exc.strerror or exc}); "
                        f"it is kept in {staging}, the previous result is where it was"
                    ) from None
            remove_path(staging)
            committed = True
            _events.append((final, f"{final} was written complete"))
    except BaseException as exc:
        if committed:
            raise  # an interrupt held back during the swap, landing after it
        with _signals_held():
            held_aside = previous.exists() or previous.is_symlink()
            if kind == "in_place" and (held_aside or not existed):
                remove_path(final)
                if held_aside:
                    os.replace(previous, final)
                _events[:] = [e for e in _events if final not in e[0].parents]  # undone whole
            if not staged_kept:
                remove_path(staging)
        if is_interrupt(exc):
            kept = "keeps its previous result" if existed else "was not created"
            _events.append((final, f"nothing new was written: {final} {kept}"))
        raise


def _swap_in(result: Path, final: Path, previous: Path) -> None:
    """Move `result` to `final`, what was there aside to `previous` first; if the move fails,
    what was there goes back (another process may have made `final` meanwhile: judged now)."""
    had = final.exists() or final.is_symlink()
    if had:
        os.replace(final, previous)
    try:
        os.replace(result, final)
    except OSError:
        if had:
            os.replace(previous, final)
        raise


def claim_folder(final: Path, command: str, inputs: Sequence[Path] = ()) -> None:
    """For a command that fills its folder step by step and resumes there (a study): `final` is
    checked as `output` checks it, but never replaced; it is created and marked as the
    command's, so that running the same command again goes on in it."""
    final = _plain(final)
    check_output(final, command, inputs, forceable=False)
    try:
        final.mkdir(parents=True, exist_ok=True)
        if _marker_command(final) != command:
            _mark(final, command)
    except OSError as exc:
        raise SlamError(f"{final}: cannot write there ({exc.strerror or exc})") from None
    _events.append(
        (final, f"{final} keeps what was finished so far; run the same command again to go on")
    )
