"""A top-down reflectivity map of the simulated returns, placed with the true poses: the picture
that shows at a glance what the sensor saw (panels dark, poles and rails bright, vegetation grey)."""

from __future__ import annotations

from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

from slam.io.atomic import atomic_path  # noqa: E402
from slam.sim.trajectory import Trajectory  # noqa: E402


class TopDownMap:
    """Mean reflectivity per cell of a ground grid, accumulated sweep by sweep."""

    def __init__(
        self, x_range: tuple[float, float], y_range: tuple[float, float], cell: float = 0.1
    ) -> None:
        self.x0, self.y0, self.cell = x_range[0], y_range[0], cell
        self.nx = int(np.ceil((x_range[1] - x_range[0]) / cell))
        self.ny = int(np.ceil((y_range[1] - y_range[0]) / cell))
        self.total = np.zeros(self.nx * self.ny)
        self.count = np.zeros(self.nx * self.ny)

    def add_sweep(
        self, points: np.ndarray, trajectory: Trajectory, start: float, period: float
    ) -> None:
        """Place one cloud (sensor frame, Ouster layout) with the pose at each point's column time."""
        hit = points["range"] > 0
        p = points[hit]
        t = start + p["t"] * 1e-9
        columns, inverse = np.unique(t, return_inverse=True)
        rot = trajectory.rotation(columns).as_matrix()[inverse]
        xyz = np.c_[p["x"], p["y"], p["z"]].astype(np.float64)
        world = np.einsum("nij,nj->ni", rot, xyz) + trajectory.position(columns)[inverse]
        ix = np.floor((world[:, 0] - self.x0) / self.cell).astype(np.int64)
        iy = np.floor((world[:, 1] - self.y0) / self.cell).astype(np.int64)
        ok = (ix >= 0) & (ix < self.nx) & (iy >= 0) & (iy < self.ny)
        flat = ix[ok] * self.ny + iy[ok]
        size = self.nx * self.ny
        self.total += np.bincount(
            flat, weights=p["reflectivity"][ok].astype(np.float64), minlength=size
        )
        self.count += np.bincount(flat, minlength=size)

    def render(self, path: Path, trajectory: Trajectory, duration: float) -> None:
        count = self.count.reshape(self.nx, self.ny)
        mean = np.where(
            count > 0, self.total.reshape(self.nx, self.ny) / np.maximum(count, 1), np.nan
        )
        (i0, i1), (j0, j1) = _bulk(count.sum(axis=1)), _bulk(count.sum(axis=0))
        mean = mean[i0 : i1 + 1, j0 : j1 + 1]
        c = self.cell
        extent = (
            self.x0 + i0 * c,
            self.x0 + (i1 + 1) * c,
            self.y0 + j0 * c,
            self.y0 + (j1 + 1) * c,
        )
        width, height = extent[1] - extent[0], extent[3] - extent[2]
        fig, ax = plt.subplots(figsize=(12, max(3.0, 12 * height / width + 1.5)))
        ax.set_facecolor("black")
        ax.imshow(
            mean.T,
            origin="lower",
            extent=extent,
            cmap="gray",
            vmin=0,
            vmax=180,
            interpolation="nearest",
        )
        xy = trajectory.position(np.linspace(0, duration, 2000))
        ax.plot(xy[:, 0], xy[:, 1], color="orange", lw=1, label="true trajectory")
        ax.plot(*xy[0, :2], "o", color="lime", ms=8, label="start")
        ax.plot(*xy[-1, :2], "s", color="red", ms=8, label="end")
        bar = 10.0 if width > 60 else (5.0 if width > 20 else 2.0)
        bx, by = extent[0] + 2, extent[2] + 1.5
        ax.plot([bx, bx + bar], [by, by], color="white", lw=3)
        ax.text(bx + bar / 2, by + 0.5, f"{bar:g} m", color="white", ha="center", va="bottom")
        ax.set(
            xlabel="east (m)",
            ylabel="north (m)",
            title="Simulated returns from above (mean reflectivity, true poses)",
        )
        ax.legend(loc="upper right", fontsize=8)
        ax.set_aspect("equal")
        with atomic_path(path) as tmp:
            fig.savefig(tmp, dpi=110, bbox_inches="tight", format="png")
        plt.close(fig)


def _bulk(mass: np.ndarray, keep: float = 0.995) -> tuple[int, int]:
    """Index range holding the central `keep` of the returns (far stray hits are cropped)."""
    cdf = np.cumsum(mass) / max(float(mass.sum()), 1.0)
    tail = (1 - keep) / 2
    return int(np.searchsorted(cdf, tail)), int(min(np.searchsorted(cdf, 1 - tail), mass.size - 1))
