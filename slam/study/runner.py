"""A study on Dask: bags, then front ends, then cells, as one task graph, so that a front end
shared by several GNSS scenarios is made once and the cells run wherever a worker is free.

Finished cells are skipped on a re-run (their cell.json says what they were made from); a failed
cell is recorded with its error and tried again on the next run; nothing is half-written. A
worker lost mid-cell (killed, out of memory, its machine gone) costs only time: the scheduler
gives the cell to another worker, which writes it afresh.
"""

from __future__ import annotations

import hashlib
import json
import logging
import os
import time
import traceback
import uuid
from collections.abc import Iterator
from contextlib import contextmanager
from dataclasses import asdict, dataclass, field
from pathlib import Path
from typing import Any

import yaml
from rich.console import Console
from rich.progress import BarColumn, MofNCompleteColumn, Progress, TextColumn, TimeElapsedColumn

from slam import __version__
from slam.config import load_config
from slam.errors import ignore_ctrl_c
from slam.io.atomic import atomic_path, remove_path
from slam.io.output_folder import claim_folder
from slam.study.cells import BagPlan, Cell, bag_plans, cells, gnss_scenarios, slug
from slam.study.spec import StudySpec
from slam.study.task_errors import TaskError
from slam.study.tasks import (
    front_end_task,
    plan_sim_config,
    prepare_bag,
    read_cell_record,
    run_cell,
    write_cell_record,
)

POLL = 0.5  # s between progress updates
CELL_PRIORITY = 10**9  # a cell is short and writes a result: before any front end that waits


@dataclass
class StudyResult:
    rows: list[dict[str, Any]]  # one per cell, in grid order
    skipped: int = 0  # finished in an earlier run
    failed: list[str] = field(default_factory=list)  # cell ids
    seconds: float = 0.0


@contextmanager
def study_client(scheduler: str | None, workers: int | None) -> Iterator[Any]:
    """A Dask client: of an existing scheduler, or of a local cluster of `workers` one-threaded
    processes (default one per core). A task's registration runs on its worker's one thread (see
    `tasks.REGISTRATION_THREADS`), so N workers use N cores and no more.

    Dask starts its workers with MALLOC_TRIM_THRESHOLD_=65536, which also turns off glibc's
    growing mmap threshold: every array over 128 KiB is then mapped, faulted in page by page and
    unmapped again. Measured on a front end: 16 times the page faults, 4 times the system time,
    27% longer, and the faults of two workers contend. Our workers start with glibc's defaults."""
    import dask
    from distributed import Client, LocalCluster

    if scheduler is not None:
        with Client(scheduler) as client:
            yield client
        return
    with (
        dask.config.set({"distributed.nanny.pre-spawn-environ.MALLOC_TRIM_THRESHOLD_": None}),
        LocalCluster(
            n_workers=workers or os.cpu_count() or 1,
            threads_per_worker=1,
            processes=True,
            dashboard_address=":0",  # no fixed port to clash with another cluster
            silence_logs=logging.ERROR,
        ) as cluster,
        Client(cluster) as client,
    ):
        client.run(ignore_ctrl_c)  # a Ctrl-C reaches the workers too: only we report it
        yield client


def run_study(
    spec: StudySpec,
    out: Path,
    scheduler: str | None = None,
    workers: int | None = None,
    console: Console | None = None,
    cache: Path | None = None,
) -> StudyResult:
    """Run the cells of `spec` not finished in `out` yet; front ends are cached in `cache`
    (default `out/cache`; a shared folder lets studies share them)."""
    started = time.perf_counter()
    base = load_config(spec.resolve(spec.config) if spec.config else None).model_dump(mode="json")
    plans = {p.name: p for p in bag_plans(spec)}
    grid = cells(list(plans.values()), spec, gnss_scenarios(spec))
    identities = {c.id: cell_identity(c, plans[c.bag], spec, base) for c in grid}  # checks inputs
    claim_folder(out, "compare")  # a study resumes in its folder, never replaces it
    cells_dir, bags_dir = out / "cells", out / "bags"
    for folder in (cells_dir, bags_dir):
        folder.mkdir(exist_ok=True)
    _remove_partials(cells_dir, bags_dir)  # left by a killed run
    _write_effective_spec(spec, base, out / "spec.yaml")
    rows: dict[str, dict[str, Any]] = {}
    for cell in grid:
        record = read_cell_record(cells_dir / cell.id / "cell.json")
        if record is not None and record[0] == identities[cell.id] and record[1]["status"] == "ok":
            rows[cell.id] = record[1]
    todo = [c for c in grid if c.id not in rows]
    result = StudyResult([], skipped=len(rows))
    if todo:
        with study_client(scheduler, workers) as client:
            dirs = (cells_dir, cache or out / "cache", bags_dir)
            _run_cells(client, todo, plans, spec, base, dirs, identities, rows, console)
        _remove_partials(cells_dir, bags_dir)  # left by a worker killed mid-cell (retried)
    result.rows = [rows[c.id] for c in grid]
    result.failed = [r["cell"] for r in result.rows if r["status"] != "ok"]
    result.seconds = time.perf_counter() - started
    return result


def _remove_partials(*folders: Path) -> None:
    """Remove what a killed writer left half-written in the study's own folders (never in a
    cache that other studies may be writing to)."""
    for folder in folders:
        for stale in folder.glob(".*.partial-*"):
            remove_path(stale)


def cell_identity(cell: Cell, plan: BagPlan, spec: StudySpec, base: dict[str, Any]) -> str:
    """What a finished cell was made from; a change to any of it runs the cell again."""
    bag: dict[str, Any] = {"entry": plan.entry.model_dump(mode="json"), "seed": plan.seed}
    if plan.path is not None:
        stat = plan.path.stat()
        bag["file"] = [str(plan.path.resolve()), stat.st_size, stat.st_mtime_ns]
    if plan.entry.simulate is not None:
        bag["simulator"] = plan_sim_config(plan, spec).model_dump(mode="json")
    identity = {
        "version": __version__,
        "bag": bag,
        "filter": cell.filter,
        "gnss": asdict(cell.gnss),
        "config": base,
        "align": spec.align,
        "cell_plots": spec.cell_plots,
    }
    return hashlib.blake2b(
        json.dumps(identity, sort_keys=True).encode(), digest_size=16
    ).hexdigest()


def _run_cells(
    client: Any,
    todo: list[Cell],
    plans: dict[str, BagPlan],
    spec: StudySpec,
    base: dict[str, Any],
    dirs: tuple[Path, Path, Path],
    identities: dict[str, str],
    rows: dict[str, dict[str, Any]],
    console: Console | None,
) -> None:
    from distributed import wait

    cells_dir, cache_dir, bags_dir = dirs
    token = uuid.uuid4().hex[:8]  # task keys unique to this run (a shared scheduler remembers)
    bags = {
        name: client.submit(
            prepare_bag, plans[name], spec, bags_dir, cache_dir, key=f"bag-{slug(name)}-{token}"
        )
        for name in sorted({c.bag for c in todo})
    }
    fronts = {
        (b, f): client.submit(
            front_end_task, bags[b], f, base, cache_dir,
            key=f"front-{slug(b)}-{slug(f)}-{token}", priority=_expected_cost(plans[b], f),
        )
        for b, f in sorted({(c.bag, c.filter) for c in todo})
    }  # fmt: skip
    futures = {
        client.submit(
            run_cell, cell, bags[cell.bag], fronts[(cell.bag, cell.filter)], spec, base,
            (cells_dir, cache_dir), identities[cell.id], key=f"cell-{cell.id}-{token}",
            priority=CELL_PRIORITY,
        ): cell
        for cell in todo
    }  # fmt: skip
    pending = set(futures)
    failed = 0
    progress = Progress(
        TextColumn("cells"),
        BarColumn(),
        MofNCompleteColumn(),
        TextColumn("{task.fields[state]}"),
        TimeElapsedColumn(),
        console=console,
        transient=False,
    )
    try:
        with progress:
            task = progress.add_task("cells", total=len(todo), state="")
            while pending:
                try:
                    done, pending = wait(pending, timeout=POLL, return_when="FIRST_COMPLETED")
                except TimeoutError:
                    done = set()
                for future in done:
                    cell = futures[future]
                    if future.status == "finished" and not isinstance(future.result(), TaskError):
                        rows[cell.id] = future.result()
                    else:
                        failed += 1
                        rows[cell.id] = _failed(cell, future, cells_dir, identities[cell.id])
                made = sum(f.done() for f in bags.values()), sum(f.done() for f in fronts.values())
                progress.update(
                    task,
                    completed=len(todo) - len(pending),
                    state=f"bags {made[0]}/{len(bags)}, front ends {made[1]}/{len(fronts)}, "
                    f"cells running {_running(client, token)}, failed {failed}",
                )
    except KeyboardInterrupt:
        client.cancel(list(futures) + list(fronts.values()) + list(bags.values()))
        raise


def _expected_cost(plan: BagPlan, filter_label: str) -> int:
    """A front end's expected cost, for Dask's priority: the longest first, so that no long one
    is left to run alone at the end. A bigger bag costs more (a simulated one: its duration), and
    a filter removes points that the registration would otherwise work on."""
    if plan.path is not None:
        files = [plan.path] if plan.path.is_file() else list(plan.path.rglob("*"))
        size = sum(f.stat().st_size for f in files if f.is_file()) / 1e6
    else:
        size = 10.0 * (plan.entry.seconds or 1000.0)
    return int(size * (1.0 if filter_label == "none" else 0.7))


def _running(client: Any, token: str) -> int:
    """Cells a worker is processing now."""
    try:
        processing = client.processing()
    except Exception:  # the scheduler is busy or gone: the count is only for the display
        return 0
    return sum(
        1
        for keys in processing.values()
        for k in keys
        if str(k).startswith("cell-") and token in str(k)
    )


def _failed(cell: Cell, future: Any, cells_dir: Path, identity: str) -> dict[str, Any]:
    """Record a failed cell: its error in one line in the row, the traceback beside it. A bad
    input comes back as a `TaskError`: its message alone, there is no traceback to keep."""
    if future.status == "finished":
        message, trace = future.result().message, ""
    else:
        error, tb = future.exception(), future.traceback()
        message = f"{type(error).__name__}: {error}"
        trace = "".join(traceback.format_tb(tb)) if tb is not None else ""
    row = {**cell.row("failed"), "error": message.splitlines()[0]}
    with atomic_path(cells_dir / cell.id) as tmp:
        tmp.mkdir()
        (tmp / "error.txt").write_text(message + "\n\n" + trace)
        write_cell_record(tmp / "cell.json", row, identity)
    return row


def _write_effective_spec(spec: StudySpec, base: dict[str, Any], path: Path) -> None:
    """The spec as run (paths resolved) and the slam config every cell started from."""
    data = spec.model_dump(mode="json")
    data["folder"] = str(spec.folder)
    with atomic_path(path) as tmp:
        tmp.write_text(yaml.safe_dump({"study": data, "slam_config": base}, sort_keys=False))
