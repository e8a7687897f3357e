"""layout.png: the layout drawn from above over the map (its point density in grey)."""

from __future__ import annotations

from pathlib import Path

import numpy as np
from matplotlib import pyplot as plt
from matplotlib.patches import Polygon as PolygonPatch

from slam.io.figures import save_figure
from slam.layout.features import Layout


def draw_layout(path: Path, layout: Layout, points: np.ndarray | None, cell: float = 0.1) -> None:
    """Map points greyed (density per `cell`), tables shaded with their low edge drawn thick,
    poles as dots, row centre lines dashed; local ENU metres."""
    fig, ax = plt.subplots(figsize=(12, 7))
    if points is not None and len(points):
        lo = points[:, :2].min(axis=0)
        hi = points[:, :2].max(axis=0)
        bins = np.maximum(((hi - lo) / cell).astype(int), 1)
        counts, xe, ye = np.histogram2d(points[:, 0], points[:, 1], bins=bins)
        ax.imshow(
            np.log1p(counts.T), origin="lower", extent=(xe[0], xe[-1], ye[0], ye[-1]),
            cmap="Greys", alpha=0.6, interpolation="nearest",
        )  # fmt: skip
    for t in layout.tables:
        patch = PolygonPatch(t.corners[:, :2], closed=True, fc="tab:blue", ec="navy", alpha=0.35)
        ax.add_patch(patch)
        ax.plot(*t.corners[:2, :2].T, color="navy", lw=1.2)  # the low edge
        ax.text(*t.centre[:2], t.id, fontsize=6, ha="center", va="center")
    for r in layout.rows:
        ax.plot(r.points[:, 0], r.points[:, 1], "--", color="tab:green", lw=0.9)
    if layout.poles:
        feet = np.array([p.foot for p in layout.poles])
        carried = np.array([p.table is not None for p in layout.poles])
        ax.plot(*feet[carried, :2].T, "o", color="tab:red", ms=2.5, label="poles")
        if (~carried).any():
            ax.plot(*feet[~carried, :2].T, "x", color="orange", ms=4, label="poles under no table")
    ax.plot([], [], color="navy", lw=1.2, label="tables (thick: low edge)")
    ax.plot([], [], "--", color="tab:green", label="row centre lines")
    ax.set_aspect("equal")
    ax.set_xlabel("east (m)")
    ax.set_ylabel("north (m)")
    ax.set_title(
        f"As-built layout: {len(layout.tables)} tables, {len(layout.poles)} poles, "
        f"{len(layout.rows)} rows"
    )
    ax.legend(loc="upper right", fontsize=8)
    save_figure(fig, Path(path))
