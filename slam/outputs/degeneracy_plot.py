"""The per-scan degeneracy measure as a picture: when, where, and along which axis the scans
stopped constraining the pose."""

from __future__ import annotations

from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402
from matplotlib.colors import LogNorm  # noqa: E402

from slam.io.figures import save_figure
from slam.odometry.degeneracy import Degeneracy  # noqa: E402

_AXES = ("roll", "pitch", "yaw", "x", "y", "z")
# Fixed room for the labels, as a tight layout leaves it: that layout measures every tick label
# of the log axis and took as long as the drawing.
_MARGINS = {"left": 0.08, "right": 0.98, "bottom": 0.06, "top": 0.96, "hspace": 0.25}
_COLORS = ("tab:purple", "tab:brown", "tab:red", "tab:blue", "tab:orange", "tab:green")


def render_degeneracy(
    path: Path,
    stamps: np.ndarray,
    positions_xy: np.ndarray,
    measures: list[Degeneracy | None],
    threshold: float,
) -> None:
    """Top: the smallest whitened eigenvalue per scan over time, coloured by the axis its
    direction points along most, with the threshold. Bottom: the trajectory from above,
    coloured by the same value (dark = degenerate)."""
    known = np.array([m is not None for m in measures], dtype=bool)
    values = np.array([m.smallest if m is not None else np.nan for m in measures])
    axis = np.array(
        [int(np.argmax(np.abs(m.direction))) if m is not None else -1 for m in measures]
    )
    t = np.asarray(stamps, dtype=np.float64) - float(stamps[0])
    fig, (top, bottom) = plt.subplots(2, 1, figsize=(10, 8), height_ratios=(1, 1.3))
    for k, (name, color) in enumerate(zip(_AXES, _COLORS, strict=True)):
        sel = known & (axis == k)
        if sel.any():
            top.scatter(t[sel], values[sel], s=4, color=color, label=f"weakest along {name}")
    top.axhline(threshold, color="black", lw=1, ls="--", label=f"threshold {threshold:g}")
    top.set_yscale("log")
    top.set_xlabel("time (s)")
    top.set_ylabel("smallest whitened eigenvalue per point")
    top.set_title("Registration degeneracy per scan (below the line: down-weighted)")
    top.legend(loc="upper right", fontsize=8, markerscale=3)
    top.grid(True, which="both", alpha=0.3)
    xy = np.asarray(positions_xy, dtype=np.float64)
    positive = values[known][values[known] > 0]
    if positive.size:
        norm = LogNorm(
            vmin=max(positive.min(), threshold / 200), vmax=max(positive.max(), threshold)
        )
        dots = bottom.scatter(
            xy[known, 0], xy[known, 1], c=np.maximum(values[known], norm.vmin), s=6,
            cmap="viridis", norm=norm,
        )  # fmt: skip
        fig.colorbar(dots, ax=bottom, label="smallest whitened eigenvalue per point")
    bottom.set_aspect("equal", adjustable="datalim")
    bottom.set_xlabel("x (m)")
    bottom.set_ylabel("y (m)")
    bottom.set_title("Where (optimized trajectory)")
    fig.subplots_adjust(**_MARGINS)
    save_figure(fig, path, dpi=110, tight=False)
