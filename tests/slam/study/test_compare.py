"""`slam compare` end to end on a tiny simulated bag, on a 2-worker local Dask cluster."""

from __future__ import annotations

import csv
import json
import os
import shutil
import signal
import subprocess
import sys
import time
from collections.abc import Callable
from pathlib import Path

import pytest
from typer.testing import CliRunner

from slam.cli import app
from slam.sim.config import SimConfig
from slam.sim.simulation import simulate

GNSS = """gnss:
  - none
  - all
  - {name: ends, outside: rows}
  - {name: out, outages: [1.5], outage_start: 1}
"""


@pytest.fixture(scope="module")
def tiny_bag(tmp_path_factory: pytest.TempPathFactory) -> Path:
    """A 6 s drive (7 m) at 512 columns in low vegetation: seconds per cell."""
    config = SimConfig.model_validate(
        {
            "drive": {"seconds": 6.0, "standstill": 1.0, "speed": 2.0},
            "lidar": {"columns": 512},
            "vegetation": {"level": "low"},
            "seed": 5,
        }
    )
    out = tmp_path_factory.mktemp("tiny_sim")
    simulate(config, out, workers=1)
    return out / "run.bag"


def write_spec(
    folder: Path,
    bag: Path,
    filters: str = "[none, min_height]",
    gnss: str = GNSS,
    odometry: str = "",
    more_bags: str = "",
) -> Path:
    """A spec over the tiny bag (and `more_bags`, entries of its list); its slam config lets 3 m
    of fixes set the heading (the drive is short) and takes extra odometry settings."""
    folder.mkdir(parents=True, exist_ok=True)
    (folder / "slam.yaml").write_text(
        "gnss: {advanced: {heading_distance: 3.0}}\n"
        + (f"odometry: {odometry}\n" if odometry else "")
    )
    spec = folder / "spec.yaml"
    spec.write_text(
        f"name: tiny study\nbags: [{{name: tiny, path: {bag}}}{more_bags}]\nfilters: {filters}\n"
        f"{gnss}"
        "config: slam.yaml\n"
    )
    return spec


def compare(spec: Path, out: Path, workers: int = 2, cache: Path | None = None) -> tuple[int, str]:
    """`slam compare`; `cache`: another study's front ends (the tests share the first one's)."""
    extra = ["--cache", str(cache)] if cache is not None else []
    result = CliRunner().invoke(
        app, ["compare", str(spec), "--out", str(out), "--workers", str(workers), *extra]
    )
    return result.exit_code, result.output


def read_rows(out: Path) -> list[dict[str, str]]:
    with open(out / "results.csv") as f:
        return list(csv.DictReader(f))


@pytest.fixture(scope="module")
def study(tiny_bag: Path, tmp_path_factory: pytest.TempPathFactory) -> tuple[Path, Path]:
    root = tmp_path_factory.mktemp("study")
    spec = write_spec(root, tiny_bag)
    code, output = compare(spec, root / "out")
    assert code == 0, output
    return spec, root / "out"


def test_sweep_on_two_workers_writes_every_cell(study: tuple[Path, Path], tiny_bag: Path) -> None:
    _, out = study
    rows = read_rows(out)
    assert len(rows) == 2 * 4
    assert {r["status"] for r in rows} == {"ok"}
    by = {(r["filter"], r["gnss"]): r for r in rows}
    for f in ("none", "min_height"):
        assert by[(f, "none")]["frame"] == "odom" and by[(f, "none")]["gnss_used"] == "0"
        assert by[(f, "all")]["frame"] == "enu"
        used = int(by[(f, "all")]["gnss_used"])
        assert 0 < int(by[(f, "out_1.5s")]["gnss_used"]) < used  # the outage withheld fixes
        ends = json.loads((out / "cells" / by[(f, "ends")]["cell"] / "run.json").read_text())
        assert ends["gnss"]["dropout"] == [f"region:{tiny_bag.parent / 'rows.geojson'}"]
        assert float(by[(f, "out_1.5s")]["outage_end_m"]) >= 0
        for gnss in ("none", "all"):
            assert 0 <= float(by[(f, gnss)]["mean_m"]) < 0.5
    assert (
        len(list((out / "cache" / "front_end").glob("*/front_end.pkl"))) == 2
    )  # one per bag and filter
    for name in (
        "results.md",
        "summary.md",
        "metric_by_variant.png",
        "error_vs_outage.png",
        "trajectories_tiny.png",
    ):
        assert (out / name).stat().st_size > 0, name
    summary = (out / "summary.md").read_text()
    assert "| tiny | none | 1 |" in summary and "Error against GNSS outage length" in summary
    cell = out / "cells" / "tiny__none__all"
    for name in ("trajectory_tum.txt", "run.json", "metrics.json", "config.yaml", "cell.json"):
        assert (cell / name).exists(), name


def test_rerun_skips_new_scenario_reuses_the_cache_config_change_invalidates(
    study: tuple[Path, Path], tiny_bag: Path, tmp_path: Path
) -> None:
    spec, finished = study
    out = tmp_path / "out"
    shutil.copytree(finished, out)
    stamps = {p: p.stat().st_mtime_ns for p in out.glob("cells/*/cell.json")}
    code, output = compare(spec, out)
    assert code == 0 and "8 done (8 from an earlier run)" in output, output
    assert stamps == {p: p.stat().st_mtime_ns for p in out.glob("cells/*/cell.json")}

    more = write_spec(
        tmp_path / "more", tiny_bag, gnss=GNSS + "  - {name: periodic, periodic: 2/1}\n"
    )
    code, output = compare(more, out)
    assert code == 0 and "10 done (8 from an earlier run)" in output, output
    rows = {r["cell"]: r for r in read_rows(out)}
    assert rows["tiny__none__periodic"]["front_end_cached"] == "True"  # no scan matching again
    assert len(list((out / "cache" / "front_end").glob("*/front_end.pkl"))) == 2

    changed = write_spec(
        tmp_path / "changed",
        tiny_bag,
        "[none]",
        "gnss: [none]\n",
        odometry="{advanced: {voxel_size: 1.5}}",
    )
    code, output = compare(changed, out)
    assert code == 0 and "1 cells: 1 done (0 from an earlier run)" in output, output
    assert len(list((out / "cache" / "front_end").glob("*/front_end.pkl"))) == 3  # a new key
    assert [r["front_end_cached"] for r in read_rows(out)] == ["False"]


def test_a_failing_cell_is_recorded_and_the_others_finish(
    tiny_bag: Path, study: tuple[Path, Path], tmp_path: Path, capfd: pytest.CaptureFixture[str]
) -> None:
    """A bad input (an unreadable bag, a missing region file) fails its cells with one line each
    and no worker traceback on the console; the other cells finish."""
    gnss = "gnss:\n  - none\n  - {name: bad_region, dropout: ['region:missing.geojson']}\n"
    (tmp_path / "broken.bag").write_text("my notes, not a bag\n")
    spec = write_spec(
        tmp_path, tiny_bag, "[none]", gnss, more_bags=", {name: broken, path: broken.bag}"
    )
    code, output = compare(spec, tmp_path / "out", cache=study[1] / "cache")
    assert code == 1, output
    rows = {(r["bag"], r["gnss"]): r for r in read_rows(tmp_path / "out")}
    assert rows[("tiny", "none")]["status"] == "ok"
    assert rows[("tiny", "bad_region")]["status"] == "failed"
    assert "missing.geojson" in rows[("tiny", "bad_region")]["error"]
    for scenario in ("none", "bad_region"):
        error = rows[("broken", scenario)]["error"]
        assert error.startswith(f"{tmp_path / 'broken.bag'}: not a readable ROS bag"), error
    assert "Failed cells" in (tmp_path / "out" / "results.md").read_text()
    assert (tmp_path / "out" / "cells" / "tiny__none__bad_region" / "error.txt").exists()
    console = capfd.readouterr()
    assert "Traceback" not in console.out + console.err and "Compute Failed" not in console.err


def test_a_killed_run_resumes_without_half_written_cells(
    tiny_bag: Path, study: tuple[Path, Path], tmp_path: Path
) -> None:
    gnss = "gnss:\n  - none\n  - all\n  - {name: out, outages: [0.5, 1, 1.5, 2, 2.5, 3], outage_start: 0.5}\n"
    spec = write_spec(tmp_path, tiny_bag, filters="[none]", gnss=gnss)
    out = tmp_path / "out"
    run = subprocess.Popen(
        [sys.executable, "-m", "slam", "compare", str(spec), "--out", str(out), "--workers", "1",
         "--cache", str(study[1] / "cache")],
        stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL, start_new_session=True,
    )  # fmt: skip
    deadline = time.monotonic() + 240
    while not list(out.glob("cells/*/cell.json")) and time.monotonic() < deadline:
        assert run.poll() is None, "the study ended before a cell finished"
        time.sleep(0.05)
    os.killpg(run.pid, signal.SIGKILL)
    run.wait()
    finished = len(list(out.glob("cells/*/cell.json")))
    assert 1 <= finished < 8
    assert not (out / "results.csv").exists()  # no table passed off as complete
    code, output = compare(spec, out, workers=1, cache=study[1] / "cache")
    assert code == 0 and f"8 done ({finished} from an earlier run)" in output, output
    assert not list(out.glob("cells/.*")) and len(read_rows(out)) == 8


def test_an_existing_scheduler_runs_the_cells(
    tiny_bag: Path, study: tuple[Path, Path], tmp_path: Path
) -> None:
    from distributed import LocalCluster

    spec = write_spec(tmp_path, tiny_bag, filters="[none]", gnss="gnss: [none, all]\n")
    with LocalCluster(
        n_workers=1, threads_per_worker=1, processes=False, dashboard_address=":0"
    ) as cluster:
        result = CliRunner().invoke(
            app,
            [
                "compare",
                str(spec),
                "--out",
                str(tmp_path / "out"),
                "--scheduler",
                cluster.scheduler_address,
                "--cache",
                str(study[1] / "cache"),
            ],
        )
        assert result.exit_code == 0, result.output
        prefixes = list(cluster.scheduler.task_prefixes)  # the cluster given ran the cells
        assert any(str(p).startswith("cell") for p in prefixes), prefixes
    assert [r["status"] for r in read_rows(tmp_path / "out")] == ["ok", "ok"]


def _worker_malloc_setting() -> str | None:
    import os

    return os.environ.get("MALLOC_TRIM_THRESHOLD_")


def test_local_workers_start_with_glibc_malloc_defaults() -> None:
    """Dask's MALLOC_TRIM_THRESHOLD_ makes every large array a fresh mapping (27% slower)."""
    from slam.study.runner import study_client

    with study_client(None, 1) as client:
        assert list(client.run(_worker_malloc_setting).values()) == [None]


def _dask(tmp_path: Path, name: str, *args: str) -> subprocess.Popen:
    """A `dask scheduler` or `dask worker` process, as a user starts one outside the command,
    in its own session (killing the group takes the worker's nanny and its child)."""
    module = {
        "scheduler": "distributed.cli.dask_scheduler",
        "worker": "distributed.cli.dask_worker",
    }
    log = (tmp_path / f"{name}.log").open("w")
    kind = name.split("-")[0]
    return subprocess.Popen(
        [sys.executable, "-m", module[kind], *args, "--no-dashboard"],
        stdout=log, stderr=subprocess.STDOUT, start_new_session=True,
    )  # fmt: skip


def _wait_for(condition: Callable[[], object], what: str, seconds: float = 120) -> object:
    deadline = time.monotonic() + seconds
    while time.monotonic() < deadline:
        value = condition()
        if value:
            return value
        time.sleep(0.05)
    raise AssertionError(f"gave up waiting for {what}")


def test_a_worker_killed_mid_cell_on_an_outside_cluster_costs_only_time(
    tiny_bag: Path, study: tuple[Path, Path], tmp_path: Path
) -> None:
    from distributed import Client

    gnss = (
        "gnss:\n  - none\n  - all\n  - {name: out, outages: [0.5, 1, 1.5, 2], outage_start: 0.5}\n"
    )
    spec = write_spec(tmp_path, tiny_bag, filters="[none]", gnss=gnss)
    out, file = tmp_path / "out", tmp_path / "scheduler.json"
    local = ["--host", "127.0.0.1"]
    processes = [_dask(tmp_path, "scheduler", "--scheduler-file", str(file), *local, "--port", "0")]
    try:
        _wait_for(file.exists, "the scheduler's file")
        address = json.loads(file.read_text())["address"]
        worker = ["--scheduler-file", str(file), "--nthreads", "1", *local]
        processes.append(_dask(tmp_path, "worker-first", *worker, "--name", "first"))
        run = subprocess.Popen(
            [sys.executable, "-m", "slam", "compare", str(spec), "--out", str(out),
             "--scheduler", address, "--cache", str(study[1] / "cache")],
            stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True,
        )  # fmt: skip
        with Client(address) as client:

            def cells_on_first() -> list[str]:
                assert run.poll() is None, "the study ended before a cell started"
                return [
                    str(k)
                    for keys in client.processing().values()
                    for k in keys
                    if str(k).startswith("cell-")
                ]

            running = _wait_for(cells_on_first, "a cell on the first worker")
            os.killpg(processes[1].pid, signal.SIGKILL)  # mid-cell: the cell and its worker gone
            processes[1].wait()
            processes.append(_dask(tmp_path, "worker-second", *worker, "--name", "second"))
            output, _ = run.communicate(timeout=300)
        assert run.returncode == 0, output
        rows = read_rows(out)
        assert len(rows) == 6 and all(r["status"] == "ok" for r in rows), rows
        killed = {k.removeprefix("cell-").rsplit("-", 1)[0] for k in running}  # its cells' ids
        finished = {p.parent.name for p in out.glob("cells/*/cell.json")}
        assert killed and killed <= finished, (killed, finished)
        assert not list(out.glob("cells/.*")) and not list(out.glob("bags/.*"))
    finally:
        for process in processes:
            if process.poll() is None:
                os.killpg(process.pid, signal.SIGKILL)
                process.wait()
