"""LiDAR sweeps computed on worker processes: each sweep depends only on the scene, the trajectory
and its own random stream (seeded by the scan index), so order and results do not depend on the
number of workers."""

from __future__ import annotations

import multiprocessing
from collections import deque
from collections.abc import Iterator
from concurrent.futures import Future, ProcessPoolExecutor

import numpy as np

from slam.errors import workers_deaf_to_ctrl_c
from slam.sim.config import SimConfig
from slam.sim.lidar import Lidar
from slam.sim.scene import Scene
from slam.sim.trajectory import Trajectory

_WORKER: tuple[Scene, Trajectory, Lidar, int] | None = None


def sweep_rng(seed: int, index: int) -> np.random.Generator:
    return np.random.default_rng([seed, 7, index])


def _init_worker(config_json: str) -> None:
    global _WORKER
    config = SimConfig.model_validate_json(config_json)
    scene = Scene(config)
    _WORKER = (scene, Trajectory(config, scene), Lidar(config.lidar), config.seed)


def _sweep(index: int) -> tuple[np.ndarray, np.ndarray]:
    assert _WORKER is not None
    scene, trajectory, lidar, seed = _WORKER
    return lidar.sweep(scene, trajectory, index * lidar.period, sweep_rng(seed, index))


def sweeps(
    config: SimConfig, scene: Scene, trajectory: Trajectory, lidar: Lidar, count: int, workers: int
) -> Iterator[tuple[np.ndarray, np.ndarray]]:
    """(points, classes) of sweeps 0..count-1, in order."""
    if workers <= 1:
        for k in range(count):
            yield lidar.sweep(scene, trajectory, k * lidar.period, sweep_rng(config.seed, k))
        return
    context = multiprocessing.get_context("spawn")  # no fork under a progress thread
    with ProcessPoolExecutor(
        workers, mp_context=context, initializer=_init_worker, initargs=(config.model_dump_json(),)
    ) as pool:
        pending: deque[Future] = deque()
        with workers_deaf_to_ctrl_c():  # the pool starts a process per submit, up to `workers`
            for submitted in range(min(count, 2 * workers)):
                pending.append(pool.submit(_sweep, submitted))
        submitted = len(pending)
        while submitted < count or pending:
            while submitted < count and len(pending) < 2 * workers:
                pending.append(pool.submit(_sweep, submitted))
                submitted += 1
            yield pending.popleft().result()
