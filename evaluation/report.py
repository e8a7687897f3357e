"""metrics.json and report.md: what `slam evaluate` writes."""

from __future__ import annotations

import json
from pathlib import Path
from typing import Any

import numpy as np

from evaluation.evaluate import Evaluation
from slam.io.atomic import atomic_path


def _json_ready(value: Any) -> Any:
    if isinstance(value, dict):
        return {str(k): _json_ready(v) for k, v in value.items()}
    if isinstance(value, list | tuple):
        return [_json_ready(v) for v in value]
    if isinstance(value, float | np.floating):
        return None if not np.isfinite(value) else float(value)
    if isinstance(value, np.integer):
        return int(value)
    return value


def write_metrics(results: list[Evaluation], path: Path) -> None:
    """One estimate: its summary; several: {"estimates": [...]}."""
    data = (
        results[0].summary() if len(results) == 1 else {"estimates": [r.summary() for r in results]}
    )
    with atomic_path(path) as tmp:
        tmp.write_text(json.dumps(_json_ready(data), indent=2))


def _fmt(v: Any, digits: int = 3) -> str:
    return "-" if v is None or (isinstance(v, float) and not np.isfinite(v)) else f"{v:.{digits}f}"


def _offset(r: Evaluation) -> str:
    """The offset, with its 1-sigma when it was estimated."""
    found = r.offset_estimate
    if found is None:
        return _fmt(r.time_offset, 4)
    return ("not estimated" if found.refused else _fmt(r.time_offset, 4)) + f" ± {found.std:.2g}"


def markdown(results: list[Evaluation], reference_name: str, plots: list[Path]) -> str:
    lines = [f"# Evaluation against {reference_name}", ""]
    opts = results[0].options
    lines += [
        f"Alignment `{opts.align}`"
        + (f" on the first {opts.align_first:g} s" if opts.align_first else "")
        + f"; per-window Δ = {opts.delta:g} s; errors in metres.",
        "",
        "| estimate | mean | median | RMSE | max | final | along/Δ | cross/Δ | total/Δ | APE RMSE | time offset (s) |",
        "| --- | ---: | ---: | ---: | ---: | ---: | ---: | ---: | ---: | ---: | ---: |",
    ]
    for r in results:
        s = r.summary()
        g, p = s["global_error"], s["per_second"]
        lines.append(
            f"| {r.name} | {_fmt(g['mean'])} | {_fmt(g['median'])} | {_fmt(g['rmse'])} | {_fmt(g['max'])} | "
            f"{_fmt(g['final'])} | {_fmt(p['along'])} | {_fmt(p['cross'])} | {_fmt(p['total'])} | "
            f"{_fmt((s['ape'] or {}).get('rmse'))} | {_offset(r)} |"
        )
    lines += [
        "",
        "Global error is horizontal; `/Δ` columns are RMSE of the displacement error per window.",
        "",
    ]
    notes = [f"- {r.name}: {note}" for r in results for note in r.notes]
    if notes:
        lines += ["**Notes**", "", *notes, ""]
    lines += [
        "## GNSS outages",
        "",
        "| estimate | outages | longest (s) | mean in outage | mean covered |",
        "| --- | ---: | ---: | ---: | ---: |",
    ]
    for r in results:
        seg = r.segments
        lines.append(
            f"| {r.name} | {seg['outages']} | {_fmt(seg['longest_outage_s'], 1)} | {_fmt(seg['outage']['mean'])} | {_fmt(seg['covered']['mean'])} |"
        )
    since = results[0].segments["since_loss"]
    lines += [
        "",
        "Good fixes: "
        + "; ".join(f"{r.name}: {r.segments['good_fixes']}" for r in results)
        + f" (an outage: more than {results[0].segments['outage_threshold_s']:g} s without one).",
        "",
        "Mean horizontal error by time since the last good fix (s):",
        "",
        "| estimate | " + " | ".join(since["bins_s"]) + " |",
        "| --- |" + " ---: |" * len(since["bins_s"]),
    ]
    for r in results:
        lines.append(
            f"| {r.name} | " + " | ".join(_fmt(m) for m in r.segments["since_loss"]["mean"]) + " |"
        )
    excluded = results[0].excluded
    if excluded:
        lines += [
            "",
            "Reference fixes excluded: "
            + ", ".join(f"{k} {v}" for k, v in sorted(excluded.items()))
            + ".",
        ]
    for r in results:
        if r.estimate_excluded:
            skipped = ", ".join(f"{k} {v}" for k, v in sorted(r.estimate_excluded.items()))
            lines += ["", f"Estimate {r.name}: rows skipped: {skipped}."]
    lines += [""] + [f"![{p.stem}]({p.name})" for p in plots] + [""]
    return "\n".join(lines)


def write_report(
    results: list[Evaluation], reference_name: str, plots: list[Path], path: Path
) -> None:
    with atomic_path(path) as tmp:
        tmp.write_text(markdown(results, reference_name, plots))
