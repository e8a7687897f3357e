"""Figures in the thesis' style: global error over time, per-second error, trajectories from
above, error against time since GNSS loss."""

from __future__ import annotations

from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

from evaluation.evaluate import Evaluation  # noqa: E402
from slam.io.figures import save_figure  # noqa: E402


def plot_all(results: list[Evaluation], out: Path) -> list[Path]:
    t0 = min(r.matched.ref.stamps[0] for r in results)
    paths = [
        out / "global_error.png",
        out / "per_second_error.png",
        out / "trajectories.png",
        out / "error_since_gnss_loss.png",
    ]

    fig, ax = plt.subplots(figsize=(8, 3.5))
    for r in results:
        e = r.global_error
        ax.plot(
            e.stamps - t0,
            e.horizontal,
            lw=1,
            label=f"{r.name} (mean {e.horizontal.mean():.3f} m, final {e.horizontal[-1]:.3f} m)",
        )
    ax.set(xlabel="time (s)", ylabel="horizontal error (m)", title="Global error over time")
    ax.grid(alpha=0.3)
    ax.legend(fontsize=8)
    save_figure(fig, paths[0])

    fig, axes = plt.subplots(2, 1, figsize=(8, 5), sharex=True)
    for r in results:
        p, s = r.per_second, r.per_second.summary()
        axes[0].plot(p.stamps - t0, p.along, lw=0.8, label=f"{r.name} (RMSE {s['along']:.3f} m)")
        axes[1].plot(p.stamps - t0, p.cross, lw=0.8, label=f"{r.name} (RMSE {s['cross']:.3f} m)")
    delta = results[0].per_second.delta
    axes[0].set(ylabel=f"along-track (m per {delta:g} s)", title="Translational error per window")
    axes[1].set(xlabel="time (s)", ylabel=f"cross-track (m per {delta:g} s)")
    for a in axes:
        a.grid(alpha=0.3)
        a.legend(fontsize=8)
    save_figure(fig, paths[1])

    fig, ax = plt.subplots(figsize=(7, 6))
    ref = results[0].matched.ref
    # From above: the two axes the reference spreads most along (x-z for KITTI's camera frame).
    a, b = sorted(np.argsort(np.ptp(ref.positions, axis=0))[-2:])
    names = ("x (east)", "y (north)", "z") if (a, b) == (0, 1) else ("x", "y", "z")
    ax.plot(
        ref.positions[:, a],
        ref.positions[:, b],
        "k-",
        lw=2,
        alpha=0.5,
        label=f"reference ({ref.name})",
    )
    for r in results:
        p = r.matched.est.positions
        ax.plot(p[:, a], p[:, b], lw=1, label=r.name)
    ax.plot(ref.positions[0, a], ref.positions[0, b], "o", color="green", ms=8, label="start")
    ax.plot(ref.positions[-1, a], ref.positions[-1, b], "s", color="red", ms=8, label="end")
    ax.set(xlabel=f"{names[a]} (m)", ylabel=f"{names[b]} (m)", title="Trajectories from above")
    ax.set_aspect("equal", adjustable="datalim")
    ax.grid(alpha=0.3)
    ax.legend(fontsize=8)
    save_figure(fig, paths[2])

    fig, ax = plt.subplots(figsize=(7, 4))
    for r in results:
        seg = r.segments
        since = seg.get("since_loss", {})
        e = r.global_error
        finite = np.isfinite(r.since_good_fix)
        ax.plot(r.since_good_fix[finite], e.horizontal[finite], ".", ms=2, alpha=0.4)
        centers = [float(b.split("-")[0]) for b in since.get("bins_s", [])]
        means = since.get("mean", [])
        ax.plot(
            [c for c, m in zip(centers, means, strict=True) if m is not None],
            [m for m in means if m is not None],
            "o-",
            label=f"{r.name}: mean per bin",
        )
    ax.set(
        xlabel="time since the last good GNSS fix (s)",
        ylabel="horizontal error (m)",
        title="Error against time since GNSS loss",
    )
    ax.grid(alpha=0.3)
    ax.legend(fontsize=8)
    save_figure(fig, paths[3])
    return paths
