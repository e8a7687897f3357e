"""`slam evaluate`: trajectories against an RTK or TUM/KITTI reference."""

from __future__ import annotations

import json
from pathlib import Path
from typing import Annotated

import numpy as np
import typer

from evaluation.alignment import ALIGN_MODES
from evaluation.evaluate import EvaluationOptions
from evaluation.evaluate import evaluate as run_evaluation
from evaluation.files import NON_FINITE, read_trajectory
from evaluation.plots import plot_all
from evaluation.reference import GnssReferenceConfig, load_reference
from evaluation.report import markdown, write_metrics, write_report
from evaluation.trajectory import QUALITIES
from slam.cli.common import ForceOption, console, err_console, reports_errors
from slam.errors import SlamError
from slam.gnss_gate import MAX_SPEED, impossible
from slam.io.output_folder import check_output, output
from slam.sim.meta import meta_origin, simulator_meta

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
    """One line per file whose NaN rows were left out (metrics.json and report.md count them)."""
    if skipped.get(NON_FINITE):
        err_console.print(
            f"[yellow]warning:[/] {path}: skipped {skipped[NON_FINITE]} rows with NaN or inf",
            highlight=False,
            soft_wrap=True,
        )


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
        bool, typer.Option("--estimate-offset", help="Estimate the time offset instead.")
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
            help="ENU origin lat,lon,alt (default: the first accepted fix that agrees with the others)."
        ),
    ] = None,
    max_speed: Annotated[
        float,
        typer.Option(
            min=0.1,
            help="m/s: a reference fix farther from the other fixes than this speed reaches is "
            "rejected as unreachable, as the mapper's gnss.max_speed.",
        ),
    ] = MAX_SPEED,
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
    if info is not None:
        meta = reference[0].parent / "meta.json"
        if lever is None and "lever_arm" in info:
            lever = tuple(info["lever_arm"])
            console.print(f"lever arm {lever} from {meta}", highlight=False)
        if origin_lla is None:
            origin_lla = meta_origin(info)
            console.print(f"ENU origin {origin_lla} from {meta}", highlight=False)
    gnss_cfg = GnssReferenceConfig(
        gnss_topic, origin_lla, wanted, fixed_std, lever or (0.0, 0.0, 0.0), max_speed
    )
    ref, gnss = load_reference(reference, gnss_cfg)
    _warn_skipped(reference[0], ref.excluded)
    windows = [_window(w) for w in dropout or []]
    options = EvaluationOptions(
        align=align,  # type: ignore[arg-type]
        align_first=align_first,
        delta=delta,
        max_gap=max_gap,
        time_offset=None if estimate_offset else time_offset,
        lever_arm=gnss_cfg.lever_arm if gnss is not None else (0.0, 0.0, 0.0),
        dropouts=[(ref.stamps[0] + a, ref.stamps[0] + b) for a, b in windows],
    )
    results = []
    for path in estimates:
        est = read_trajectory(_estimate_file(path))
        _warn_skipped(path, est.excluded)
        est.name = path.name if path.is_dir() else path.stem
        try:
            results.append(run_evaluation(est, ref, options, gnss))
        except ValueError as exc:
            raise SlamError(f"{path}: {exc}") from exc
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
