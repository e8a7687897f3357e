"""What a study's workers run: make or find a bag, its front end (cached), and a cell (the back end
for one GNSS scenario, the outputs and the evaluation). Plain functions of picklable arguments,
so any Dask worker that sees the same file system can run them."""

from __future__ import annotations

import json
import time
from collections.abc import Iterable
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
from scipy.spatial.transform import Rotation

from evaluation.evaluate import Evaluation, EvaluationOptions, evaluate
from evaluation.reference import GnssReferenceConfig, load_reference
from evaluation.run_folder import run_folder
from frontends.chain import chain_from_names, split_names
from slam.config import SlamConfig
from slam.errors import SlamError
from slam.gnss.dropout import GnssDropout
from slam.graph.solve import FrontEnd, MapperResult, solve
from slam.io.atomic import atomic_path
from slam.io.extrinsics import Extrinsics, resolve_extrinsics
from slam.io.open_source import open_source
from slam.io.trajectory_files import read_trajectory, write_tum
from slam.mapper import Mapper
from slam.outputs.ply import read_map_ply_chunks
from slam.outputs.run_outputs import write_outputs
from slam.outputs.run_report import run_report
from slam.sim.config import SimConfig, sim_config
from slam.sim.meta import apply_meta_defaults, meta_origin, simulator_meta
from slam.sim.simulation import bag_name
from slam.sim.simulation import simulate as run_simulation
from slam.study.cache import FrontEndCache, content_hash, front_end_key
from slam.study.cells import BagInput, BagPlan, Cell, slug
from slam.study.spec import StudySpec
from slam.study.task_errors import hands_on_errors

REGISTRATION_THREADS = 1  # a Dask worker thread is the unit of parallelism: one core per task
MAP_XY_CELL = 0.5  # m: the map under the trajectories picture, one point per cell
PICTURE_CHUNK = 1 << 20  # map points read at a time for it


@dataclass(frozen=True)
class FrontEndInfo:
    key: str
    cached: bool  # found in the cache rather than computed by this study run
    seconds: float  # what computing it took (when it was computed)


@hands_on_errors
def prepare_bag(plan: BagPlan, spec: StudySpec, bags_dir: Path, cache_dir: Path) -> BagInput:
    """A recorded bag as it is; a simulated one made once into `bags_dir/NAME/` (in one rename,
    so a folder there is always complete). Either way hashed once, for the front-end cache."""
    if plan.path is not None:
        beside = plan.path.parent / "reference_tum.txt"
        if plan.entry.reference is not None:
            reference: tuple[Path, ...] = (spec.resolve(plan.entry.reference),)
        else:
            reference = (beside,) if beside.exists() else ()
        rows = plan.path.parent / "rows.geojson"
        paths, simulated, rows_file = (plan.path,), False, rows if rows.exists() else None
    else:
        folder = bags_dir / slug(plan.name)
        config = plan_sim_config(plan, spec)
        if not folder.exists():
            with atomic_path(folder) as tmp:
                run_simulation(config, tmp, workers=1)  # a worker is one process: no pool in it
        paths, simulated, rows_file = (folder / bag_name(config),), True, folder / "rows.geojson"
        reference = (folder / "reference_tum.txt",)
    content = content_hash(paths, memo=cache_dir / "bag_hashes")
    return BagInput(plan.name, paths, reference, rows_file, simulated, content)


def plan_sim_config(plan: BagPlan, spec: StudySpec) -> SimConfig:
    """The simulator config of a simulated bag, with the spec's overrides (validated: a bad file
    is named before any work starts)."""
    assert plan.entry.simulate is not None
    path = spec.resolve(plan.entry.simulate)
    if not path.is_file():
        raise SlamError(f"{path}: no such simulator config (bag {plan.name})")
    overrides = {"drive.seconds": plan.entry.seconds, "lidar.columns": plan.entry.columns}
    return sim_config(path, {**overrides, "seed": plan.seed})


def cell_config(base: dict[str, Any], bag: BagInput) -> tuple[SlamConfig, Extrinsics]:
    """The cell's config with the bag's mounting and origin filled in, and where each came from."""
    config = SlamConfig.model_validate(base)
    extrinsics = resolve_extrinsics(config, list(bag.paths))
    apply_meta_defaults(config, bag.paths[0])
    config.odometry.advanced.threads = REGISTRATION_THREADS
    return config, extrinsics


@hands_on_errors
def front_end_task(
    bag: BagInput, filter_label: str, base: dict[str, Any], cache_dir: Path
) -> FrontEndInfo:
    """The bag's front end under this filter: from the cache, else computed and stored."""
    config, _ = cell_config(base, bag)
    chain = chain_from_names(split_names(filter_label))
    key = front_end_key(bag.content, chain.config(), config)

    def make(spill: Path) -> FrontEnd:
        mapper = Mapper(config, chain if chain.filters else None)
        with open_source(list(bag.paths), config.input) as source:
            front = mapper.front_end(source, read_gnss=True, spill=spill)
        front.filter_report = chain.report()
        return front

    about = {"bag": [str(p) for p in bag.paths], "filters": chain.config()}
    t0 = time.perf_counter()
    cached = FrontEndCache(cache_dir / "front_end").make_if_missing(key, make, about)
    return FrontEndInfo(key, cached, 0.0 if cached else time.perf_counter() - t0)


@hands_on_errors
def run_cell(
    cell: Cell,
    bag: BagInput,
    front: FrontEndInfo,
    spec: StudySpec,
    base: dict[str, Any],
    dirs: tuple[Path, Path],
    identity: str,
) -> dict[str, Any]:
    """Solve the cached front end for the cell's GNSS scenario, write a `slam run` folder with
    its evaluation into `cells/ID/` (in one rename; cell.json last), and return its table row."""
    cells_dir, cache_dir = dirs
    t0 = time.perf_counter()
    config, extrinsics = cell_config(base, bag)
    config.gnss.enabled = cell.gnss.enabled
    config.gnss.dropout = cell.gnss.dropout_specs(bag.rows, bag.name)
    config.output.plots = spec.cell_plots
    dropout = GnssDropout.from_specs(config.gnss.dropout)
    front_end = FrontEndCache(cache_dir / "front_end").load(front.key)
    result = solve(front_end, config, dropout)
    result.seconds = {**front_end.seconds, **result.seconds}
    report = run_report(
        list(bag.paths), front_end.source_format, config, result, front_end.filter_report,
        dropout, sum(front_end.seconds.values()) + result.seconds.get("graph", 0.0)
        + result.seconds.get("loops", 0.0), extrinsics,
    )  # fmt: skip
    report["study"] = {
        "cell": cell.id,
        "front_end_cache": front.key,
        "front_end_cached": front.cached,
    }
    with atomic_path(cells_dir / cell.id) as tmp:
        write_outputs(result, config, tmp, report)
        evaluation = _evaluate(tmp, result, bag, config, spec.align)
        summary = evaluation.summary()
        (tmp / "metrics.json").write_text(json.dumps(summary, indent=2))
        _write_picture_data(tmp, evaluation)
        row = {
            **cell.row("ok"),
            "mean_m": summary["global_error"]["mean"],
            "final_m": summary["global_error"]["final"],
            "max_m": summary["global_error"]["max"],
            "per_s_along_m": summary["per_second"]["along"],
            "per_s_cross_m": summary["per_second"]["cross"],
            "per_s_total_m": summary["per_second"]["total"],
            "ape_rmse_m": (summary["ape"] or {}).get("rmse"),
            "outage_end_m": _error_at_outage_end(evaluation, cell, result),
            "gnss_used": report["gnss"]["used"],
            "closures": len(result.loops.accepted) if result.loops is not None else 0,
            "frame": result.frame,
            "runtime_s": time.perf_counter() - t0,
            "front_end_s": front.seconds,
            "front_end_cached": front.cached,
            "error": "",
        }
        write_cell_record(tmp / "cell.json", row, identity)
    return row


def write_cell_record(path: Path, row: dict[str, Any], identity: str) -> None:
    """cell.json: the row and what the cell was made from (a re-run skips it while that holds)."""
    with atomic_path(path) as tmp:
        tmp.write_text(json.dumps({"identity": identity, "row": row}, indent=2, default=_plain))


def read_cell_record(path: Path) -> tuple[str, dict[str, Any]] | None:
    try:
        record = json.loads(path.read_text())
        return record["identity"], record["row"]
    except (OSError, ValueError, KeyError, TypeError):
        return None


def _plain(value: Any) -> Any:
    if isinstance(value, np.generic):
        return value.item()
    raise TypeError(f"{type(value).__name__} is not JSON serializable")


def _evaluate(
    folder: Path, result: MapperResult, bag: BagInput, config: SlamConfig, align: str
) -> Evaluation:
    """The cell's trajectory against the bag's reference: a TUM file, else the bag's own RTK
    fixes in the run's ENU frame (same origin, so no offset is mistaken for error), read with the
    cell's stamps and GNSS gate. Outages are
    the run's, as `slam evaluate cells/ID` has them: the fixes it used (gnss_used.csv, after its
    time, region and periodic dropouts and its gate), from the run folder just written."""
    lever = tuple(config.gnss.lever_arm or (0.0, 0.0, 0.0))
    meta = simulator_meta(bag.paths[0])
    origin = result.origin or (meta_origin(meta) if meta is not None else None)
    sources = list(bag.reference) or list(bag.paths)
    reading = GnssReferenceConfig(None, origin, lever_arm=lever).as_run(config)
    ref, gnss = load_reference(sources, reading)
    options = EvaluationOptions(
        align=("none" if result.frame == "enu" else "start") if align == "auto" else align,  # type: ignore[arg-type]
        lever_arm=lever if gnss is not None else (0.0, 0.0, 0.0),
    )
    run = run_folder(folder)
    estimate = read_trajectory(folder / "trajectory_tum.txt")
    estimate.name = folder.name
    return evaluate(estimate, ref, options, gnss, run and run.gnss)


def _error_at_outage_end(evaluation: Evaluation, cell: Cell, result: MapperResult) -> float | None:
    """Horizontal error at the last reference epoch of the studied outage (None if the drive
    ends first)."""
    if cell.gnss.outage is None:
        return None
    end = float(result.stamps[0]) + cell.gnss.outage[1]
    stamps = evaluation.global_error.stamps
    if end > stamps[-1]:
        return None
    return float(evaluation.global_error.horizontal[np.searchsorted(stamps, end, "right") - 1])


def _write_picture_data(folder: Path, evaluation: Evaluation) -> None:
    """What the study's trajectories picture needs, in the reference frame: the aligned estimate,
    the reference at the same epochs, the error over time, and the map thinned to its highest
    point per cell (panels and poles stand out of the ground), read from map.ply in chunks."""
    matched = evaluation.matched
    write_tum(matched.est, folder / "trajectory_aligned_tum.txt")
    chunks = (p for p, _, _ in read_map_ply_chunks(folder / "map.ply", PICTURE_CHUNK))
    xyz = highest_per_cell(chunks, evaluation.to_reference, MAP_XY_CELL)
    np.savez_compressed(
        folder / "picture.npz",
        map_xyz=xyz.astype(np.float32),
        estimate_xy=matched.est.positions[:, :2],
        reference_xy=matched.ref.positions[:, :2],
        error_t=evaluation.global_error.stamps - evaluation.global_error.stamps[0],
        error_m=evaluation.global_error.horizontal,
    )


def highest_per_cell(
    chunks: Iterable[np.ndarray], to_reference: tuple[Rotation, np.ndarray], cell: float
) -> np.ndarray:
    """The highest of the points (moved by `to_reference`) in each `cell` square, over chunks of
    points: memory follows the cells, not the points."""
    r, t = to_reference
    best = np.zeros((0, 3))
    for points in chunks:
        moved = r.apply(points) + t if len(points) else np.zeros((0, 3))
        both = np.concatenate([best, moved])
        both = both[np.argsort(-both[:, 2], kind="stable")]
        keys = np.floor(both[:, :2] / cell).astype(np.int64)
        _, first = np.unique(keys, axis=0, return_index=True)
        best = both[first]
    return best
