"""A study's pictures: the metric per variant (grouped bars per bag), error against outage
length, and every variant's trajectory over one map."""

from __future__ import annotations

from collections import defaultdict
from pathlib import Path
from typing import Any

import numpy as np

from evaluation.plots import plt
from slam.io.figures import save_figure
from slam.study.cells import slug


def plot_study(rows: list[dict[str, Any]], cells_dir: Path, out: Path) -> list[Path]:
    ok = [r for r in rows if r["status"] == "ok"]
    paths = []
    if any(r.get("outage_s") is None for r in ok):
        paths.append(plot_metric_by_variant(ok, out / "metric_by_variant.png"))
    if any(r.get("outage_s") is not None for r in ok):
        paths.append(plot_error_vs_outage(ok, out / "error_vs_outage.png"))
    for bag in sorted({r["bag"] for r in ok}):
        path = plot_trajectories(
            [r for r in ok if r["bag"] == bag], cells_dir, out / f"trajectories_{slug(bag)}.png"
        )
        if path is not None:
            paths.append(path)
    return paths


def plot_metric_by_variant(rows: list[dict[str, Any]], path: Path, metric: str = "mean_m") -> Path:
    """One panel per GNSS scenario; per bag a group of bars, one per filter (the final error
    as a dot on each bar)."""
    rows = [r for r in rows if r.get("outage_s") is None]
    scenarios = list(dict.fromkeys(r["gnss"] for r in rows))
    bags = list(dict.fromkeys(r["bag"] for r in rows))
    filters = list(dict.fromkeys(r["filter"] for r in rows))
    fig, axes = plt.subplots(
        1, len(scenarios), figsize=(max(5.0, 1.2 * len(bags) * len(filters)) * len(scenarios) / 2 + 2, 4.2),
        squeeze=False, sharey=False, layout="constrained",
    )  # fmt: skip
    width = 0.8 / len(filters)
    colors = plt.get_cmap("tab10")
    by_key = {(r["gnss"], r["bag"], r["filter"]): r for r in rows}
    for ax, scenario in zip(axes[0], scenarios, strict=True):
        for k, name in enumerate(filters):
            x = np.arange(len(bags)) + (k - (len(filters) - 1) / 2) * width
            cells = [by_key.get((scenario, b, name)) for b in bags]
            values = [c[metric] if c else np.nan for c in cells]
            finals = [c["final_m"] if c else np.nan for c in cells]
            ax.bar(x, values, width, label=name, color=colors(k % 10))
            ax.plot(x, finals, "k.", markersize=6, label="final" if k == 0 else None)
        ax.set_xticks(np.arange(len(bags)), bags, rotation=20, ha="right")
        ax.set_title(f"GNSS: {scenario}")
        ax.set_ylabel("mean global error (m)")
        ax.grid(axis="y", alpha=0.3)
    axes[0][-1].legend(fontsize=8, loc="best")
    fig.suptitle("Pre-filters compared (bars: mean horizontal error; dots: final error)")
    save_figure(fig, path)
    return path


def plot_error_vs_outage(rows: list[dict[str, Any]], path: Path) -> Path:
    """Per bag: mean, final and end-of-outage error against outage length, a line per filter."""
    rows = [r for r in rows if r.get("outage_s") is not None]
    bags = list(dict.fromkeys(r["bag"] for r in rows))
    fig, axes = plt.subplots(
        1, len(bags), figsize=(5.5 * len(bags), 4.2), squeeze=False, layout="constrained"
    )
    colors = plt.get_cmap("tab10")
    for ax, bag in zip(axes[0], bags, strict=True):
        series: dict[str, list[dict[str, Any]]] = defaultdict(list)
        for r in rows:
            if r["bag"] == bag:
                series[r["filter"]].append(r)
        for k, (name, cells) in enumerate(series.items()):
            cells.sort(key=lambda r: r["outage_s"])
            x = [r["outage_s"] for r in cells]
            color = colors(k % 10)
            for key, style, label in (
                ("mean_m", "-o", "mean"), ("final_m", "--s", "final"), ("outage_end_m", ":^", "at outage end"),
            ):  # fmt: skip
                y = [np.nan if r.get(key) is None else r[key] for r in cells]
                ax.plot(x, y, style, color=color, label=f"{name}: {label}", markersize=4)
        ax.set_xscale("log", base=2)
        lengths = sorted({r["outage_s"] for r in rows})
        ax.set_xticks(lengths, [f"{v:g}" for v in lengths])
        ax.minorticks_off()
        ax.set_xlabel("GNSS outage (s)")
        ax.set_ylabel("horizontal error (m)")
        ax.set_title(bag)
        ax.grid(alpha=0.3, which="both")
        ax.legend(fontsize=7)
    fig.suptitle("Error against GNSS outage length")
    save_figure(fig, path)
    return path


def plot_trajectories(rows: list[dict[str, Any]], cells_dir: Path, path: Path) -> Path | None:
    """Every variant's aligned trajectory over the map of one cell (no filter and the most GNSS
    when there is such a cell) with the reference; below, each variant's error over time."""
    pictures = {r["cell"]: cells_dir / r["cell"] / "picture.npz" for r in rows}
    pictures = {k: v for k, v in pictures.items() if v.exists()}
    if not pictures:
        return None
    shown = [r for r in rows if r["cell"] in pictures]
    underlay = max(
        shown, key=lambda r: (r["filter"] == "none", r["gnss"] == "all", r.get("gnss_used") or 0)
    )
    with np.load(pictures[underlay["cell"]]) as data:
        m, ref = data["map_xyz"], data["reference_xy"]
    series = []
    for r in shown:
        with np.load(pictures[r["cell"]]) as data:
            series.append((r, data["estimate_xy"], data["error_t"], data["error_m"]))
    tracks = [ref] + [xy for _, xy, _, _ in series]
    low_xy = np.min([tr.min(axis=0) for tr in tracks], 0)
    high_xy = np.max([tr.max(axis=0) for tr in tracks], 0)
    margin = max(10.0, 0.15 * float(np.max(high_xy - low_xy)))  # the drive and what is beside it
    span = high_xy - low_xy + 2 * margin
    map_height = float(np.clip(10.0 * span[1] / span[0], 2.5, 8.0))  # a long row: a low panel
    fig, (ax, err_ax) = plt.subplots(
        2, 1, figsize=(10, map_height + 4.0), layout="constrained", height_ratios=(map_height, 3.5)
    )
    if len(m):
        low, high = np.percentile(m[:, 2], [5, 99])
        ax.scatter(
            m[:, 0], m[:, 1], c=m[:, 2], cmap="Greys", vmin=low, vmax=high, s=1.5, linewidths=0,
            label=f"map, darker is higher ({underlay['filter']}, {underlay['gnss']})",
        )  # fmt: skip
    ax.plot(ref[:, 0], ref[:, 1], "k--", linewidth=1.2, label="reference")
    colors = plt.get_cmap("tab20")
    for k, (r, xy, t, e) in enumerate(series):
        label = f"{r['filter']}, {r['gnss']} ({r['mean_m']:.3f} m)"
        ax.plot(xy[:, 0], xy[:, 1], color=colors(k % 20), linewidth=0.9, label=label)
        err_ax.plot(t, e, color=colors(k % 20), linewidth=0.9, label=label)
    ax.set_xlim(low_xy[0] - margin, high_xy[0] + margin)
    ax.set_ylim(low_xy[1] - margin, high_xy[1] + margin)
    ax.set_aspect("equal", adjustable="box")
    ax.set_xlabel("x (m)")
    ax.set_ylabel("y (m)")
    ax.set_title(f"{rows[0]['bag']}: every variant, aligned as evaluated (mean error)")
    ax.legend(fontsize=7, loc="upper right", markerscale=6)  # "best" would search the map
    err_ax.set_xlabel("time (s)")
    err_ax.set_ylabel("horizontal error (m)")
    err_ax.grid(alpha=0.3)
    err_ax.set_title("Global error over time")
    save_figure(fig, path)
    return path
