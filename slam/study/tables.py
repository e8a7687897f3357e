"""A study's tables: results.csv and results.md (one row per cell) and summary.md (the variants
ranked, and the error against outage length)."""

from __future__ import annotations

import csv
import io
import math
from collections import defaultdict
from pathlib import Path
from typing import Any

from slam.io.atomic import atomic_path

COLUMNS = (
    "bag", "filter", "gnss", "outage_s", "status", "mean_m", "final_m", "max_m", "per_s_along_m",
    "per_s_cross_m", "per_s_total_m", "ape_rmse_m", "outage_end_m", "gnss_used", "closures",
    "frame", "runtime_s", "front_end_s", "front_end_cached", "error", "cell",
)  # fmt: skip
MARKDOWN = (
    ("bag", "bag"), ("filter", "filter"), ("gnss", "GNSS"), ("mean_m", "mean (m)"),
    ("final_m", "final (m)"), ("per_s_along_m", "per-s along"), ("per_s_cross_m", "per-s cross"),
    ("per_s_total_m", "per-s total"), ("ape_rmse_m", "APE RMSE"), ("runtime_s", "cell (s)"), ("front_end_s", "front end (s)"),
    ("status", "status"),
)  # fmt: skip


def fmt(value: Any) -> str:
    if value is None or value == "":
        return ""
    if isinstance(value, bool):
        return "yes" if value else "no"
    if isinstance(value, float):
        return "nan" if math.isnan(value) else f"{value:.3f}"
    return str(value)


def write_tables(rows: list[dict[str, Any]], out: Path, title: str) -> list[Path]:
    paths = [out / "results.csv", out / "results.md", out / "summary.md"]
    buffer = io.StringIO()
    writer = csv.DictWriter(buffer, fieldnames=COLUMNS, extrasaction="ignore")
    writer.writeheader()
    for row in rows:
        writer.writerow({k: row.get(k, "") for k in COLUMNS})
    texts = [buffer.getvalue(), results_markdown(rows, title), summary_markdown(rows, title)]
    for path, text in zip(paths, texts, strict=True):
        with atomic_path(path) as tmp:
            tmp.write_text(text)
    return paths


def _table(header: list[str], body: list[list[str]]) -> str:
    lines = ["| " + " | ".join(header) + " |", "|" + "---|" * len(header)]
    lines += ["| " + " | ".join(cells) + " |" for cells in body]
    return "\n".join(lines) + "\n"


def results_markdown(rows: list[dict[str, Any]], title: str) -> str:
    body = [[fmt(row.get(key)) for key, _ in MARKDOWN] for row in rows]
    text = f"# {title}: every cell\n\nGlobal error is horizontal; per-second errors are RMSE.\n\n"
    text += _table([label for _, label in MARKDOWN], body)
    failed = [r for r in rows if r["status"] != "ok"]
    if failed:
        text += "\n## Failed cells\n\n" + "".join(
            f"- `{r['cell']}`: {r['error']}\n" for r in failed
        )
    return text


def summary_markdown(rows: list[dict[str, Any]], title: str) -> str:
    ok = [r for r in rows if r["status"] == "ok"]
    text = f"# {title}: summary\n\n{len(ok)} of {len(rows)} cells finished.\n"
    text += _ranking(ok)
    text += _outage_table(ok)
    return text


def _ranking(rows: list[dict[str, Any]]) -> str:
    """Filters ranked by mean error within each bag and GNSS scenario, and overall by their mean
    error relative to `none` on the same bag and scenario (or by mean rank without `none`)."""
    groups: dict[tuple[str, str], list[dict[str, Any]]] = defaultdict(list)
    for r in rows:
        if r.get("outage_s") is None:
            groups[(r["bag"], r["gnss"])].append(r)
    if not groups:
        return ""
    text = "\n## Pre-filters by mean global error\n\n"
    relative: dict[str, list[float]] = defaultdict(list)
    ranks: dict[str, list[int]] = defaultdict(list)
    body = []
    for (bag, gnss), group in sorted(groups.items()):
        ranked = sorted(group, key=lambda r: r["mean_m"])
        base = next((r["mean_m"] for r in group if r["filter"] == "none"), None)
        for rank, r in enumerate(ranked, 1):
            ranks[r["filter"]].append(rank)
            change = ""
            if base:
                relative[r["filter"]].append(r["mean_m"] / base)
                change = f"{r['mean_m'] / base - 1:+.0%}"
            body.append(
                [bag, gnss, str(rank), r["filter"], fmt(r["mean_m"]), fmt(r["final_m"]), change]
            )
    text += _table(["bag", "GNSS", "rank", "filter", "mean (m)", "final (m)", "vs none"], body)
    filters = sorted(
        ranks, key=lambda f: (_mean(relative[f]) if relative[f] else math.inf, _mean(ranks[f]))
    )
    text += "\n**Overall** (mean over bags and scenarios):\n\n"
    text += _table(
        ["place", "filter", "error relative to none", "mean rank"],
        [
            [
                str(i),
                f,
                f"{_mean(relative[f]):.2f}x" if relative[f] else "",
                f"{_mean(ranks[f]):.1f}",
            ]
            for i, f in enumerate(filters, 1)
        ],
    )
    return text


def _outage_table(rows: list[dict[str, Any]]) -> str:
    """Mean, final and end-of-outage error per outage length, for each bag and filter."""
    outages = [r for r in rows if r.get("outage_s") is not None]
    if not outages:
        return ""
    lengths = sorted({r["outage_s"] for r in outages})
    series: dict[tuple[str, str], dict[float, dict[str, Any]]] = defaultdict(dict)
    for r in outages:
        series[(r["bag"], r["filter"])][r["outage_s"]] = r
    text = "\n## Error against GNSS outage length\n\nEach cell: mean / final / at the outage's end (m).\n\n"
    body = []
    for (bag, filt), by_length in sorted(series.items()):
        cells = []
        for length in lengths:
            r = by_length.get(length)
            cells.append(
                ""
                if r is None
                else f"{fmt(r['mean_m'])} / {fmt(r['final_m'])} / {fmt(r['outage_end_m']) or 'n/a'}"
            )
        body.append([bag, filt, *cells])
    return text + _table(["bag", "filter", *[f"{length:g} s" for length in lengths]], body)


def _mean(values: list[float] | list[int]) -> float:
    return sum(values) / len(values) if values else math.nan
