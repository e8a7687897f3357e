"""A PNG preview of each raster: the values in colour with a colour bar, a scale bar and the
CRS's easting and northing on the axes, as a GIS view shows them."""

from __future__ import annotations

from pathlib import Path

import numpy as np
from matplotlib.figure import Figure

from slam.export.rasters import NODATA, RasterGrid
from slam.io.figures import save_figure

MAX_PIXELS = 1600  # cells per side drawn at most; a larger raster is shown with a stride
STYLE = {
    "dtm": ("terrain", "ground height (m)"),
    "dsm": ("viridis", "surface height (m)"),
    "vegetation_height": ("YlGn", "vegetation above ground (m)"),
    "intensity": ("gray", "mean intensity"),
}


def scale_bar_length(width: float) -> float:
    """A round length (1, 2 or 5 times a power of ten) near a fifth of `width` metres."""
    target = max(width / 5.0, 1e-3)
    power = 10.0 ** np.floor(np.log10(target))
    return float(max(s * power for s in (1.0, 2.0, 5.0) if s * power <= target))


def render_preview(path: Path, name: str, values: np.ndarray, grid: RasterGrid, title: str) -> None:
    """Write the picture of raster `name` (rows, columns; NODATA transparent)."""
    stride = max(1, int(np.ceil(max(values.shape) / MAX_PIXELS)))
    shown = np.ma.masked_equal(values[::stride, ::stride], NODATA)
    cmap, label = STYLE[name]
    extent = (
        grid.x0,
        grid.x0 + grid.columns * grid.cell,
        grid.y_top - grid.rows * grid.cell,
        grid.y_top,
    )
    fig = Figure(figsize=(9, 7))
    ax = fig.add_subplot()
    if shown.count():
        lo, hi = np.percentile(shown.compressed(), [1, 99])
    else:
        lo, hi = 0.0, 1.0
    image = ax.imshow(
        shown, cmap=cmap, extent=extent, vmin=lo, vmax=max(hi, lo + 1e-6), interpolation="nearest"
    )
    fig.colorbar(image, ax=ax, label=label, shrink=0.8)
    width = extent[1] - extent[0]
    bar = scale_bar_length(width)
    x, y = extent[0] + 0.05 * width, extent[2] + 0.05 * (extent[3] - extent[2])
    ax.plot([x, x + bar], [y, y], color="black", linewidth=4, solid_capstyle="butt")
    ax.text(x + bar / 2, y, f"{bar:g} m\n", ha="center", va="bottom", fontsize=9)
    ax.set_xlabel("easting (m)")
    ax.set_ylabel("northing (m)")
    ax.ticklabel_format(useOffset=False, style="plain")
    ax.set_aspect("equal")
    ax.set_title(title)
    save_figure(fig, path)
