"""The study cache: each bag's front end (pre-filtered, registered scans and submaps) stored under
a hash of what it depends on, the bag's content and the filter and odometry config, so that a
new GNSS scenario does not redo scan matching. An entry is a folder: the front end's pickle and
its submaps, one file each, read back one at a time where they are used (a long drive's
submaps are never all in memory).

Safe under concurrent workers on one file system: a key is computed under an exclusive lock
(`fcntl.flock`), and written to a temporary name, then renamed; a worker that waited on the
lock finds the entry made and makes nothing.
"""

from __future__ import annotations

import fcntl
import hashlib
import json
import pickle
from collections.abc import Callable, Iterator
from contextlib import contextmanager
from pathlib import Path
from typing import Any

from slam import __version__
from slam.config import SlamConfig
from slam.graph.solve import FrontEnd
from slam.graph.submap_spill import SpilledSubmap
from slam.io.atomic import atomic_path

CHUNK = 8 << 20
FRONT_END_FILE = "front_end.pkl"
SUBMAPS_FOLDER = "submaps"


def content_hash(paths: list[Path] | tuple[Path, ...], memo: Path | None = None) -> str:
    """BLAKE2b of the bag's bytes (every file of a ROS2 bag folder, in name order), streamed. With
    `memo`, a hash is kept per file path, size and mtime, so a large bag is read once."""
    digest = hashlib.blake2b(digest_size=16)
    for path in paths:
        path = Path(path)
        files = sorted(p for p in path.rglob("*") if p.is_file()) if path.is_dir() else [path]
        for f in files:
            digest.update(f.name.encode())
            digest.update(_file_hash(f, memo).encode())
    return digest.hexdigest()


def _file_hash(path: Path, memo: Path | None) -> str:
    stat = path.stat()
    identity = f"{path.resolve()}:{stat.st_size}:{stat.st_mtime_ns}"
    memo_file = None
    if memo is not None:
        memo_file = memo / f"{hashlib.blake2b(identity.encode(), digest_size=16).hexdigest()}.hash"
        if memo_file.exists():
            return memo_file.read_text().strip()
    digest = hashlib.blake2b(digest_size=16)
    with open(path, "rb") as f:
        while chunk := f.read(CHUNK):
            digest.update(chunk)
    value = digest.hexdigest()
    if memo_file is not None:
        memo.mkdir(parents=True, exist_ok=True)
        _write_atomic(memo_file, value.encode())
    return value


def front_end_key(bag_hash: str, filters: list[dict[str, Any]], config: SlamConfig) -> str:
    """What a front end depends on: the bag, every filter's parameters, and the config sections
    the streaming pass reads (the thread count excepted: it changes speed, not results)."""
    odometry = config.odometry.model_dump(mode="json")
    odometry["advanced"].pop("threads", None)
    identity = {
        "version": __version__,
        "bag": bag_hash,
        "filters": filters,
        "input": config.input.model_dump(mode="json"),
        "odometry": odometry,
        "submaps": config.submaps.model_dump(mode="json"),
        "imu": config.imu.model_dump(mode="json"),
    }
    text = json.dumps(identity, sort_keys=True)
    return hashlib.blake2b(text.encode(), digest_size=16).hexdigest()


class FrontEndCache:
    """`make_if_missing(key, make)` stores `make`'s front end unless the key has one; `load`
    reads it."""

    def __init__(self, folder: Path) -> None:
        self.folder = Path(folder)
        self.folder.mkdir(parents=True, exist_ok=True)

    def path(self, key: str) -> Path:
        return self.folder / key / FRONT_END_FILE

    def has(self, key: str) -> bool:
        return self.path(key).exists()

    def load(self, key: str) -> FrontEnd:
        with open(self.path(key), "rb") as f:
            front: FrontEnd = pickle.load(f)
        for submap in front.submaps:
            if isinstance(submap, SpilledSubmap):
                submap.move_to(self.folder / key / SUBMAPS_FOLDER)
        return front

    def make_if_missing(
        self,
        key: str,
        make: Callable[[Path], FrontEnd],
        about: dict[str, Any] | None = None,
    ) -> bool:
        """Whether the entry was there already; else `make(folder)`'s front end is stored, its
        submaps kept in `folder`, which becomes part of the entry. Nothing is loaded: the
        cells that use the entry load it."""
        if self.has(key):
            return True
        with self._locked(key):
            if self.has(key):  # made by another worker while this one waited
                return True
            with atomic_path(self.folder / key) as entry:
                entry.mkdir()
                front = make(entry / SUBMAPS_FOLDER)
                data = pickle.dumps(front, protocol=pickle.HIGHEST_PROTOCOL)
                (entry / FRONT_END_FILE).write_bytes(data)
            if about is not None:
                _write_atomic(self.folder / f"{key}.json", json.dumps(about, indent=2).encode())
            return False

    @contextmanager
    def _locked(self, key: str) -> Iterator[None]:
        with open(self.folder / f"{key}.lock", "w") as lock:
            fcntl.flock(lock, fcntl.LOCK_EX)
            try:
                yield
            finally:
                fcntl.flock(lock, fcntl.LOCK_UN)


def _write_atomic(path: Path, data: bytes) -> None:
    with atomic_path(path) as tmp:
        tmp.write_bytes(data)
