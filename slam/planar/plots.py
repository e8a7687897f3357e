"""Pictures of the 2D outputs: the scatter map, the occupancy grid, the room's walls, the layers'
objects."""

from __future__ import annotations

from pathlib import Path
from typing import TYPE_CHECKING

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

from slam.io.figures import save_figure  # noqa: E402

if TYPE_CHECKING:
    from slam.planar.layers import LayerResult, TrackedObject
    from slam.planar.occupancy import OccupancyGrid
    from slam.planar.room import Room
    from slam.planar.track import PlanarTrack

MAX_DRAWN = 400_000  # points drawn in a scatter; more only blacken the same pixels


def _thin(points: np.ndarray, rng: np.random.Generator) -> np.ndarray:
    if len(points) <= MAX_DRAWN:
        return points
    return points[rng.choice(len(points), MAX_DRAWN, replace=False)]


def plot_map2d(points: np.ndarray, noise: np.ndarray, track: PlanarTrack, path: Path) -> None:
    """The map's returns, transparent so that density shows, DBSCAN's noise in red, the
    odometry in blue."""
    rng = np.random.default_rng(0)
    fig, ax = plt.subplots(figsize=(8, 8))
    kept = _thin(points[~noise], rng)
    ax.scatter(
        kept[:, 0],
        kept[:, 1],
        s=1,
        c="black",
        alpha=0.15,
        linewidths=0,
        label=f"map ({(~noise).sum()} returns)",
    )
    if noise.any():
        dropped = _thin(points[noise], rng)
        ax.scatter(
            dropped[:, 0],
            dropped[:, 1],
            s=4,
            c="tab:red",
            alpha=0.8,
            linewidths=0,
            label=f"DBSCAN noise ({noise.sum()})",
        )
    ax.plot(track.x, track.y, c="tab:blue", lw=1, label="odometry")
    ax.set_aspect("equal")
    ax.set_xlabel("x [m]")
    ax.set_ylabel("y [m]")
    ax.legend(loc="upper right", markerscale=4)
    save_figure(fig, path)


def plot_occupancy(grid: OccupancyGrid, occupied: float, free: float, path: Path) -> None:
    """The map_server image as it will be loaded: black occupied, white free, grey unknown."""
    image = grid.trinary(occupied, free)
    rows, cols = image.shape
    x0, y0 = grid.origin
    fig, ax = plt.subplots(figsize=(8, 8))
    ax.imshow(
        image,
        cmap="gray",
        vmin=0,
        vmax=255,
        interpolation="nearest",
        extent=(x0, x0 + cols * grid.resolution, y0, y0 + rows * grid.resolution),
    )
    ax.set_xlabel("x [m]")
    ax.set_ylabel("y [m]")
    ax.set_title(f"occupancy grid, {grid.resolution:.3g} m cells")
    save_figure(fig, path)


def plot_room(points: np.ndarray, room: Room, path: Path) -> None:
    """Returns, fitted walls corner to corner, the filled gaps and the room's dimensions."""
    fig, ax = plt.subplots(figsize=(8, 7))
    ax.scatter(points[:, 0], points[:, 1], s=3, c="black", alpha=0.5, linewidths=0, label="returns")
    for seg in room.lines:
        (x1, y1), (x2, y2) = seg.ends
        ax.plot([x1, x2], [y1, y2], c="tab:gray", lw=0.8, ls=":")
    for wall in room.walls:
        (x1, y1), (x2, y2) = wall.segment.ends
        ax.plot([x1, x2], [y1, y2], c="tab:blue", lw=1)
        mid = 0.5 * (wall.segment.ends[0] + wall.segment.ends[1])
        inward = mid + 0.25 * (room.centre - mid) / max(np.linalg.norm(room.centre - mid), 1e-9)
        ax.annotate(
            f"{wall.segment.length:.3f} m",
            inward,
            color="tab:blue",
            fontsize=9,
            ha="center",
            va="center",
        )
    if len(room.filled):
        ax.scatter(
            room.filled[:, 0],
            room.filled[:, 1],
            s=8,
            c="tab:orange",
            zorder=3,
            label=f"filled gaps ({len(room.filled)} points)",
        )
    ax.scatter([0], [0], marker="^", c="tab:green", s=60, label="scanner")
    a, b = room.dimensions
    ax.set_title(f"room {a:.3f} × {b:.3f} m, area {room.area:.2f} m²")
    ax.set_aspect("equal")
    ax.set_xlabel("x [m]")
    ax.set_ylabel("y [m]")
    ax.legend(loc="upper right")
    save_figure(fig, path)


def plot_layers(layers: list[LayerResult], objects: list[TrackedObject], path: Path) -> None:
    """Left: the layers from above with the fitted circles; right: each object's radius over
    height (its extent over the layers)."""
    fig, (top, side) = plt.subplots(1, 2, figsize=(13, 5.5), width_ratios=[1.6, 1])
    heights = [layer.height for layer in layers]
    norm = plt.Normalize(
        min(heights), max(heights) if max(heights) > min(heights) else min(heights) + 1
    )
    cmap = plt.get_cmap("viridis")
    for layer in layers:
        colour = cmap(norm(layer.height))
        top.scatter(
            layer.points[:, 0], layer.points[:, 1], s=1, color=colour, alpha=0.4, linewidths=0
        )
        for circle in layer.circles:
            top.add_patch(
                plt.Circle(circle.centre, circle.radius, fill=False, color=colour, lw=0.8)
            )
    top.set_aspect("equal")
    centres = np.array([c for obj in objects for c in obj.centres])
    if len(centres):  # the wall's stretch with the objects, not the whole room
        reach = max(obj.max_radius for obj in objects)
        top.set_xlim(centres[:, 0].min() - 4 * reach, centres[:, 0].max() + 4 * reach)
        top.set_ylim(centres[:, 1].min() - 3 * reach, centres[:, 1].max() + 2 * reach)
    top.set_xlabel("x [m]")
    top.set_ylabel("y [m]")
    top.set_title(f"{len(layers)} layers from above, circles per object and layer")
    fig.colorbar(plt.cm.ScalarMappable(norm=norm, cmap=cmap), ax=top, label="height [m]")
    for k, obj in enumerate(objects):
        side.plot(
            np.array(obj.radii) * 1000,
            obj.heights,
            marker="o",
            ms=3,
            label=f"object {k}: max r {obj.max_radius * 1000:.1f} mm",
        )
    side.set_xlabel("radius [mm]")
    side.set_ylabel("height [m]")
    side.set_title("objects over the layers")
    if objects:
        side.legend(fontsize=8)
    save_figure(fig, path)
