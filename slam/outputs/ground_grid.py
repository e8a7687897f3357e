"""Mean value per cell of a grid on the ground plane and its picture from above, grey on black with
the trajectory over it: the drawing behind both the simulator's `topdown.png` and the mapper's
`map_topdown.png` (the thesis' Fig. 4.1)."""

from __future__ import annotations

import math
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402
from mpl_toolkits.axes_grid1.anchored_artists import AnchoredSizeBar  # noqa: E402

from slam.io.figures import save_figure

# Line styles of comparison tracks by name; other names get matplotlib's next colour, dotted.
_TRACK_STYLES = {
    "reference": {"color": "cyan", "linestyle": "-"},
    "odometry": {"color": "violet", "linestyle": "--"},
}
_GREY_LEVELS = 256  # the levels of matplotlib's colour maps
PICTURE_INCHES = 12.0  # along the picture's longer side
PICTURE_DPI = 110
_LINK_STYLES = {
    "loop closure": {"color": "lime", "linestyle": "-"},
    "rejected closure": {"color": "red", "linestyle": ":"},
}


class GroundGrid:
    """Sum and count of a per-point value in square cells over a fixed x, y range; points outside
    the range are ignored, so that the grid can be filled piece by piece."""

    def __init__(
        self, x_range: tuple[float, float], y_range: tuple[float, float], cell: float = 0.1
    ) -> None:
        self.x0, self.y0, self.cell = x_range[0], y_range[0], cell
        self.nx = int(np.ceil((x_range[1] - x_range[0]) / cell))
        self.ny = int(np.ceil((y_range[1] - y_range[0]) / cell))
        # float32: a picture needs no more, and a park's grid has millions of cells (counts are
        # exact up to 2**24 returns a cell)
        self.total = np.zeros(self.nx * self.ny, np.float32)
        self.count = np.zeros(self.nx * self.ny, np.float32)

    def add(self, xy: np.ndarray, values: np.ndarray) -> None:
        """Accumulate `values` (N,) at the ground positions `xy` (N, 2); only the span of cells
        the points reach is counted anew, so that a piece of a large map costs what it covers."""
        ix = np.floor((xy[:, 0] - self.x0) / self.cell).astype(np.int64)
        iy = np.floor((xy[:, 1] - self.y0) / self.cell).astype(np.int64)
        ok = (ix >= 0) & (ix < self.nx) & (iy >= 0) & (iy < self.ny)
        flat = ix[ok] * self.ny + iy[ok]
        if not flat.size:
            return
        first = int(flat.min())
        flat -= first
        span = slice(first, first + int(flat.max()) + 1)
        weights = np.asarray(values, dtype=np.float64)[ok]
        self.total[span] += np.bincount(flat, weights=weights)
        self.count[span] += np.bincount(flat)

    def save_picture(
        self,
        path: Path,
        track: np.ndarray,
        *,
        title: str,
        track_label: str,
        value_range: tuple[float, float] | None = None,
        extra_tracks: dict[str, np.ndarray] | None = None,
        links: dict[str, np.ndarray] | None = None,
    ) -> None:
        """Write the PNG: the mean per cell, cropped to the bulk of the returns, in grey from
        `value_range` (default: equalized, each cell by its rank), `track` (M, 2+) in
        orange from a green start to a red end, `extra_tracks` under it, `links` (name to
        (K, 2, 2) segments, e.g. loop closures) over it, a scale bar in metres."""
        count = self.count.reshape(self.nx, self.ny)
        mass = (count.sum(axis=1, dtype=np.float64), count.sum(axis=0, dtype=np.float64))
        (i0, i1), (j0, j1) = _bulk(mass[0]), _bulk(mass[1])
        count = count[i0 : i1 + 1, j0 : j1 + 1]
        total = self.total.reshape(self.nx, self.ny)[i0 : i1 + 1, j0 : j1 + 1]
        mean = np.full(count.shape, np.nan, np.float32)
        np.divide(total, count, out=mean, where=count > 0)
        if value_range is None:
            _equalize(mean)
            vmin, vmax = 0.0, 1.0
        else:
            vmin, vmax = value_range
        c = self.cell
        extent = (
            self.x0 + i0 * c,
            self.x0 + (i1 + 1) * c,
            self.y0 + j0 * c,
            self.y0 + (j1 + 1) * c,
        )
        width, height = extent[1] - extent[0], extent[3] - extent[2]
        fig, ax = plt.subplots(figsize=_figure_size(width, height))
        ax.set_facecolor("black")
        picture = _grey(mean.T, vmin, vmax)
        del mean  # the picture holds what is drawn
        ax.imshow(picture, origin="lower", extent=extent, interpolation="nearest")
        ax.plot(track[:, 0], track[:, 1], color="orange", lw=1, label=track_label)
        if len(track):
            ax.plot(*track[0, :2], "o", color="lime", ms=8, label="start")
            ax.plot(*track[-1, :2], "s", color="red", ms=8, label="end")
        for name, xy in (extra_tracks or {}).items():  # drawn under the trajectory
            style = _TRACK_STYLES.get(name, {"linestyle": ":"})
            ax.plot(xy[:, 0], xy[:, 1], lw=1, label=name, zorder=1.9, **style)
        for name, segments in (links or {}).items():
            style = _LINK_STYLES.get(name, {"color": "cyan"})
            for k, (a, b) in enumerate(np.asarray(segments).reshape(-1, 2, 2)):
                ax.plot(
                    [a[0], b[0]], [a[1], b[1]], lw=1.5, label=None if k else name, zorder=3,
                    **style,
                )  # fmt: skip
        bar = _round_length(max(width, height) / 8)
        scale = AnchoredSizeBar(
            ax.transData,
            bar,
            f"{bar:g} m",
            "lower left",
            color="white",
            size_vertical=max(width, height) / 400,
            label_top=True,
            pad=0.5,
            sep=4,
        )
        scale.patch.set(facecolor="black", edgecolor="none", alpha=0.6)  # legible on bright cells
        ax.add_artist(scale)
        ax.set(xlabel="east (m)", ylabel="north (m)", title=title)
        ax.legend(loc="upper right", fontsize=8)
        ax.set_aspect("equal")
        save_figure(fig, path, dpi=PICTURE_DPI)


def _bulk(mass: np.ndarray, keep: float = 0.995) -> tuple[int, int]:
    """Index range holding the central `keep` of the returns (far stray hits are cropped); all of
    it when there are none."""
    if mass.sum() == 0:
        return 0, mass.size - 1
    cdf = np.cumsum(mass) / float(mass.sum())
    tail = (1 - keep) / 2
    return int(np.searchsorted(cdf, tail)), int(min(np.searchsorted(cdf, 1 - tail), mass.size - 1))


def _grey(values: np.ndarray, vmin: float, vmax: float) -> np.ndarray:
    """The values as grey RGBA bytes from `vmin` (black) to `vmax` (white), as matplotlib's
    "gray" colour map gives them, and opaque black where NaN (the axes' own colour): coloured
    before matplotlib resamples the picture (colouring the resampled floats is most of the
    drawing's time), and opaque, which spares matplotlib's premultiplied copies of the picture.
    Worked out in one copy of the values, in their own precision (float32 at least), as
    matplotlib does."""
    levels = plt.get_cmap("gray")(np.arange(_GREY_LEVELS), bytes=True)
    scaled = np.array(values, dtype=np.result_type(values, np.float32))
    with np.errstate(invalid="ignore"):
        scaled -= vmin
        scaled /= vmax - vmin if vmax != vmin else np.inf  # one value: all black, as matplotlib
        scaled *= _GREY_LEVELS
        np.clip(scaled, 0, _GREY_LEVELS - 1, out=scaled)
    hidden = ~np.isfinite(scaled)
    scaled[hidden] = 0
    rgba = levels[scaled.astype(np.uint8)]
    rgba[hidden, :3] = 0
    return rgba


def _equalize(mean: np.ndarray) -> None:
    """Replace the cells shown (not NaN) by their rank among them, 0 to 1, in place: Ouster
    intensity, reflectivity and KITTI reflectance differ by orders of magnitude, near returns
    are far brighter than distant ones, and a few retro-reflectors would otherwise turn the rest
    black."""
    shown = np.isfinite(mean)
    values = mean[shown]
    if values.size:
        rank = np.searchsorted(np.sort(values), values, side="right")
        mean[shown] = np.divide(rank, values.size, out=values, casting="same_kind")


def _figure_size(width: float, height: float) -> tuple[float, float]:
    """Inches: PICTURE_INCHES along the longer side, the other in proportion plus room for
    labels."""
    side = PICTURE_INCHES
    if width >= height:
        return side, max(3.0, side * height / width + 1.5)
    return max(4.0, side * width / height + 1.5), side


def _round_length(most: float) -> float:
    """The longest of 1, 2, 5 × 10^k metres not over `most`."""
    unit = 10.0 ** math.floor(math.log10(most))
    return max((m * unit for m in (1, 2, 5) if m * unit <= most), default=unit)
