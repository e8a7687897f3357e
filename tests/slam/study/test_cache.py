from __future__ import annotations

import multiprocessing
import time
from pathlib import Path

import numpy as np

from slam.config import SlamConfig
from slam.graph.solve import FrontEnd
from slam.graph.submap_spill import SpilledSubmap, spill_submap
from slam.graph.submaps import Submap
from slam.study.cache import FrontEndCache, content_hash, front_end_key


def tiny_front(n: int = 3) -> FrontEnd:
    poses = np.stack([np.eye(4)] * n)
    poses[:, 0, 3] = np.arange(n)
    return FrontEnd(np.arange(n, dtype=float), poses, [None] * n, [], [], None, None, {"nodes": n})


def test_content_hash_follows_the_bytes_and_is_remembered(tmp_path: Path) -> None:
    bag = tmp_path / "a.bag"
    bag.write_bytes(b"x" * 1000)
    memo = tmp_path / "memo"
    first = content_hash([bag], memo)
    assert len(list(memo.iterdir())) == 1
    assert content_hash([bag], memo) == first == content_hash([bag])
    bag.write_bytes(b"x" * 999 + b"y")
    assert content_hash([bag], memo) != first  # size and mtime are in the memo's key
    folder = tmp_path / "ros2"
    folder.mkdir()
    (folder / "metadata.yaml").write_text("m")
    (folder / "ros2_0.db3").write_bytes(b"d")
    before = content_hash([folder])
    (folder / "ros2_0.db3").write_bytes(b"e")
    assert content_hash([folder]) != before


def test_front_end_key_changes_with_what_the_front_end_depends_on() -> None:
    config = SlamConfig()
    key = front_end_key("bag", [{"name": "min_height", "min_z": 0.2}], config)
    assert key == front_end_key("bag", [{"name": "min_height", "min_z": 0.2}], SlamConfig())
    assert key != front_end_key("other", [{"name": "min_height", "min_z": 0.2}], config)
    assert key != front_end_key("bag", [{"name": "min_height", "min_z": 0.3}], config)
    changed = SlamConfig()
    changed.odometry.advanced.voxel_size = 1.0
    assert key != front_end_key("bag", [{"name": "min_height", "min_z": 0.2}], changed)
    threads = SlamConfig()
    threads.odometry.advanced.threads = 1  # speed only
    gnss = SlamConfig()
    gnss.gnss.enabled = False  # the back end's business
    assert key == front_end_key("bag", [{"name": "min_height", "min_z": 0.2}], threads)
    assert key == front_end_key("bag", [{"name": "min_height", "min_z": 0.2}], gnss)


def _slow_make(folder: str, log: str) -> tuple[bool, int]:
    def make(spill: Path) -> FrontEnd:
        with open(log, "a") as f:
            f.write("made\n")
        time.sleep(1.0)
        return tiny_front(5)

    cache = FrontEndCache(Path(folder))
    cached = cache.make_if_missing("k", make)
    return cached, len(cache.load("k").stamps)


def test_concurrent_workers_make_an_entry_once(tmp_path: Path) -> None:
    log = tmp_path / "log.txt"
    with multiprocessing.get_context("spawn").Pool(2) as pool:
        results = pool.starmap(_slow_make, [(str(tmp_path / "c"), str(log))] * 2)
    assert log.read_text().count("made") == 1
    assert sorted(cached for cached, _ in results) == [False, True]
    assert all(n == 5 for _, n in results)
    assert sorted(p.name for p in (tmp_path / "c").iterdir()) == ["k", "k.lock"]


def test_a_failed_make_stores_nothing(tmp_path: Path) -> None:
    cache = FrontEndCache(tmp_path)

    def broken(spill: Path) -> FrontEnd:
        raise RuntimeError("bag unreadable")

    try:
        cache.make_if_missing("k", broken)
    except RuntimeError:
        pass
    assert not cache.has("k")
    cached = cache.make_if_missing("k", lambda spill: tiny_front())
    assert not cached and cache.load("k").counts == {"nodes": 3}
    assert cache.make_if_missing("k", broken)  # there: not made again


def test_an_entry_keeps_its_submaps_on_disk_and_reads_them_back(tmp_path: Path) -> None:
    rng = np.random.default_rng(0)
    clouds = [rng.normal(size=(50 + k, 3)).astype(np.float32) for k in range(3)]

    def make(spill: Path) -> FrontEnd:
        front = tiny_front(6)
        front.submaps = [
            spill_submap(Submap(2 * k, 2 * k + 1, c, None, np.full(len(c), 2 * k)), spill)
            for k, c in enumerate(clouds)
        ]
        return front

    cache = FrontEndCache(tmp_path / "c")
    cached = cache.make_if_missing("k", make)
    loaded = cache.load("k")
    assert not cached
    assert [p.name for p in (tmp_path / "c").iterdir() if p.name.startswith(".")] == []
    # the entry was renamed after `make`: the loaded submaps read it where it is now
    assert all(isinstance(s, SpilledSubmap) for s in loaded.submaps)
    assert all(s.path.parent == tmp_path / "c" / "k" / "submaps" for s in loaded.submaps)
    for submap, cloud in zip(loaded.submaps, clouds, strict=True):
        np.testing.assert_array_equal(submap.points, cloud)
        assert submap.intensity is None and len(submap.node) == len(cloud)
