"""`slam evaluate`: trajectories against an RTK or TUM/KITTI reference."""

from __future__ import annotations

import json
from dataclasses import replace
from pathlib import Path
from typing import Annotated

import numpy as np
import pymap3d
import typer

from evaluation.evaluate import EvaluationOptions
from evaluation.evaluate import evaluate as run_evaluation
from evaluation.plots import plot_all
from evaluation.reference import GnssEpochs, GnssReferenceConfig, is_bag, load_reference
from evaluation.report import markdown, write_metrics, write_report
from evaluation.run_folder import RunFolder, run_folder
from slam.cli.common import ForceOption, console, err_console, reports_errors
from slam.config import GnssConfig
from slam.errors import SlamError
from slam.geometry.alignment import ALIGN_MODES
from slam.geometry.trajectory import QUALITIES, Trajectory
from slam.gnss.gate import MAX_SPEED, impossible
from slam.io.output_folder import check_output, output
from slam.io.trajectory_files import SKIPPED_ROWS, read_trajectory
from slam.sim.meta import meta_origin, simulator_meta

Origin = tuple[float, float, float]
SAME_ORIGIN = 1e-3  # m: origins closer than this are one

EXAMPLES = """
[bold]Examples[/]

  slam evaluate out/trajectory_tum.txt --reference sim/reference_tum.txt --out eval/
  slam evaluate runs/park/                       [dim]# a `slam run` folder: its own reference[/]
  slam evaluate out/ --reference run.bag --align none --lever-arm -0.25,0,0.35 --out eval/
  slam evaluate a.txt b.txt c.txt --reference gt.txt --align se3 --out compare/   [dim]# one table[/]
  slam evaluate est.txt --reference gt.txt --estimate-offset --dropout 30-90 --out eval/
"""


def _floats(text: str | None, n: int, flag: str) -> tuple[float, ...] | None:
    if text is None:
        return None
    try:
        values = tuple(float(v) for v in text.split(","))
    except ValueError:
        values = ()
    if len(values) != n:
        raise SlamError(f"{flag} {text}: expected {n} comma-separated numbers")
    return values


def _window(text: str) -> tuple[float, float]:
    try:
        a, b = (float(v) for v in text.split("-", 1))
    except ValueError:
        raise SlamError(f"--dropout {text}: expected START-END in seconds from the start") from None
    if b <= a:
        raise SlamError(f"--dropout {text}: the end must come after the start")
    return a, b


def _estimate_file(path: Path) -> Path:
    if path.is_dir():
        candidate = path / "trajectory_tum.txt"
        if not candidate.exists():
            raise SlamError(f"{path}: a run folder needs trajectory_tum.txt")
        return candidate
    if not path.exists():
        raise SlamError(f"{path}: no such file or directory")
    return path


def default_reference(estimate: Path) -> list[Path]:
    """The reference of a `slam run` folder: the simulator's truth beside the bag, else the bag."""
    report = estimate / "run.json"
    if not estimate.is_dir() or not report.exists():
        raise SlamError(f"{estimate}: give --reference (only a `slam run` folder has a default)")
    try:
        bags = [Path(p) for p in json.loads(report.read_text())["input"]["paths"]]
    except (ValueError, KeyError, TypeError) as exc:
        raise SlamError(f"{report}: not a slam run report ({exc.__class__.__name__})") from exc
    truth = bags[0].parent / "reference_tum.txt"
    if truth.exists():
        console.print(f"reference {truth}", highlight=False)
        return [truth]
    console.print(f"reference: GNSS of {bags[0]}", highlight=False)
    return bags


def _warn_skipped(path: Path, skipped: dict[str, int]) -> None:
    """One line per file whose rows were left out (metrics.json and report.md count them)."""
    why = ", ".join(f"{skipped[k]} {what}" for k, what in SKIPPED_ROWS.items() if skipped.get(k))
    if why:
        err_console.print(
            f"[yellow]warning:[/] {path}: skipped {why}", highlight=False, soft_wrap=True
        )


def _origin_note(given: Origin | None, run: RunFolder | None) -> str | None:
    """The line that says a forced --origin is not the run's own, and by how much."""
    if given is None or run is None or run.origin is None:
        return None
    offset = float(np.linalg.norm(pymap3d.geodetic2enu(*run.origin, *given)))
    if offset <= SAME_ORIGIN:
        return None
    return (
        f"--origin is {offset:.3f} m from the run's own ENU origin {run.origin} "
        f"({run.path / 'map.json'}): the errors include that offset"
    )


class References:
    """The reference in each ENU origin asked for, read once per origin and run config (a bag's
    GNSS moves with the origin, and is read with the run's stamps and gate; a trajectory file is
    neither)."""

    def __init__(self, paths: list[Path], config: GnssReferenceConfig) -> None:
        self.paths, self.config = paths, config
        self.loaded: dict[tuple, tuple[Trajectory, GnssEpochs | None]] = {}

    def at(
        self, origin: Origin | None, source: str, config: GnssReferenceConfig | None = None
    ) -> tuple[Trajectory, GnssEpochs | None]:
        config = replace(config or self.config, origin=origin)
        bag = is_bag(self.paths[0])
        key = (
            (origin, config.topic, config.stamp_source, config.gate.model_dump_json())
            if bag
            else ()
        )
        if key not in self.loaded:
            if bag and origin is not None:
                console.print(f"ENU origin {origin} from {source}", highlight=False)
            self.loaded[key] = load_reference(self.paths, config)
            _warn_skipped(self.paths[0], self.loaded[key][0].excluded)
        return self.loaded[key]


@reports_errors
def evaluate(
    estimates: Annotated[
        list[Path], typer.Argument(help="TUM or KITTI trajectories, or `slam run` output folders.")
    ],
    out: Annotated[
        Path, typer.Option("--out", "-o", help="Folder for metrics.json, report.md and the plots.")
    ],
    reference: Annotated[
        list[Path] | None,
        typer.Option(
            "--reference",
            "-r",
            help="TUM/KITTI file, or a bag whose GNSS topic is the reference (several files for a "
            "split bag). Default for a `slam run` folder: reference_tum.txt beside its bag, else "
            "the bag's GNSS.",
        ),
    ] = None,
    align: Annotated[
        str, typer.Option(help="none | start (start pose known) | se3 | 4dof.")
    ] = "start",
    align_first: Annotated[
        float | None, typer.Option(help="Align (se3/4dof) on the first S seconds only.")
    ] = None,
    delta: Annotated[
        float, typer.Option(min=0.01, help="Window of the per-second error (s).")
    ] = 1.0,
    max_gap: Annotated[
        float, typer.Option(min=0.0, help="Largest gap interpolated over (s).")
    ] = 0.25,
    time_offset: Annotated[
        float, typer.Option(help="Constant offset added to the estimates' stamps (s).")
    ] = 0.0,
    estimate_offset: Annotated[
        bool,
        typer.Option(
            "--estimate-offset",
            help="Estimate the time offset instead, with its 1-sigma; refused (left at 0) where "
            "the drive cannot tell it, as a straight row at constant speed after alignment.",
        ),
    ] = False,
    gnss_topic: Annotated[
        str | None, typer.Option(help="NavSatFix topic of a bag reference.")
    ] = None,
    qualities: Annotated[
        str, typer.Option(help="Fix qualities used as reference: rtk_fixed, rtk_float, single.")
    ] = "rtk_fixed",
    fixed_std: Annotated[
        float, typer.Option(help="Largest horizontal std (m) of an RTK-fixed fix.")
    ] = 0.05,
    lever_arm: Annotated[
        str | None,
        typer.Option(
            help="GNSS antenna in the estimate's body frame, x,y,z (m); default from a simulator's meta.json."
        ),
    ] = None,
    origin: Annotated[
        str | None,
        typer.Option(
            help="ENU origin lat,lon,alt of a bag reference (default: a run's own, from its "
            "map.json; else a simulator's meta.json; else the first accepted fix that agrees with "
            "the others)."
        ),
    ] = None,
    max_speed: Annotated[
        float | None,
        typer.Option(
            min=0.1,
            help="m/s: a reference fix farther from the other fixes than this speed reaches is "
            "rejected as unreachable, as the mapper's gnss.max_speed (default: a run's own, from "
            f"its config.yaml, else {MAX_SPEED:g}).",
        ),
    ] = None,
    dropout: Annotated[
        list[str] | None,
        typer.Option(help="START-END seconds from the reference start without GNSS (repeatable)."),
    ] = None,
    plots: Annotated[bool, typer.Option("--plots/--no-plots", help="Write the figures.")] = True,
    force: ForceOption = False,
) -> None:
    """Evaluate trajectories: global error over time, per-second error along and across track,
    APE/RPE as evo computes them, and errors split by GNSS availability.

    Writes metrics.json (metres and seconds), report.md and, unless --no-plots, the global error over
    time, the per-second error, the trajectories from above and the error against time since GNSS
    loss. Several estimates give one comparison table.
    """
    if align not in ALIGN_MODES:
        raise SlamError(f"--align {align}: choose from {', '.join(ALIGN_MODES)}")
    wanted = tuple(q.strip() for q in qualities.split(",") if q.strip())
    if not wanted or any(q not in QUALITIES[1:-1] for q in wanted):
        raise SlamError(f"--qualities {qualities}: choose from rtk_fixed, rtk_float, single")
    lever = _floats(lever_arm, 3, "--lever-arm")
    origin_lla = _floats(origin, 3, "--origin")
    if origin_lla is not None and impossible(np.array([origin_lla]))[0]:
        raise SlamError(f"--origin {origin}: not a latitude, longitude and altitude on Earth")
    reference = reference or default_reference(estimates[0])
    check_output(out, "evaluate", [*estimates, *reference], force)
    info = simulator_meta(reference[0]) if reference[0].suffix != ".txt" else None
    meta = reference[0].parent / "meta.json"
    if info is not None and lever is None and "lever_arm" in info:
        lever = tuple(info["lever_arm"])
        console.print(f"lever arm {lever} from {meta}", highlight=False)
    gate = GnssConfig() if max_speed is None else GnssConfig(max_speed=max_speed)
    gnss_cfg = GnssReferenceConfig(
        gnss_topic, None, wanted, fixed_std, lever or (0.0, 0.0, 0.0), gate
    )
    references = References(reference, gnss_cfg)
    windows = [_window(w) for w in dropout or []]
    options = EvaluationOptions(
        align=align,  # type: ignore[arg-type]
        align_first=align_first,
        delta=delta,
        max_gap=max_gap,
        time_offset=None if estimate_offset else time_offset,
        lever_arm=gnss_cfg.lever_arm if is_bag(reference[0]) else (0.0, 0.0, 0.0),
    )
    results = []
    for path in estimates:
        run = run_folder(path)
        if origin_lla is not None:
            origin, source = origin_lla, "--origin"
        elif run is not None and run.origin is not None:
            origin, source = run.origin, str(run.path / "map.json")
        elif info is not None:
            origin, source = meta_origin(info), str(meta)
        else:
            origin, source = None, "the first accepted fix"
        own = gnss_cfg.as_run(run.config, max_speed) if run and run.config else None
        ref, gnss = references.at(origin, source, own)
        est = read_trajectory(_estimate_file(path))
        _warn_skipped(path, est.excluded)
        est.name = path.name if path.is_dir() else path.stem
        dropouts = [(ref.stamps[0] + a, ref.stamps[0] + b) for a, b in windows]
        try:
            results.append(
                run_evaluation(
                    est, ref, replace(options, dropouts=dropouts), gnss, run and run.gnss
                )
            )
        except ValueError as exc:
            raise SlamError(f"{path}: {exc}") from exc
        mismatch = _origin_note(origin_lla, run) if gnss is not None else None
        results[-1].notes += [mismatch] if mismatch else []
        for note in results[-1].notes:
            err_console.print(f"[yellow]note:[/] {path}: {note}", highlight=False, soft_wrap=True)
    with output(out, "evaluate", [*estimates, *reference], force) as staging:
        figures = plot_all(results, staging) if plots else []
        write_metrics(results, staging / "metrics.json")
        write_report(results, ref.name, figures, staging / "report.md")
    console.print(markdown(results, ref.name, []), highlight=False)
    console.print(
        f"wrote {out / 'metrics.json'}, {out / 'report.md'}"
        + (f" and {len(figures)} plots" if figures else "")
    )


evaluate.__doc__ = (evaluate.__doc__ or "") + "\n\n" + EXAMPLES
