"""The solar park's geometry, deterministic from the config and a seed.

World frame = local ENU at the GNSS origin: x east (along the rows), y north, z up. Panels face south:
each table's low edge is on its south side.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from scipy.ndimage import gaussian_filter

from slam.sim.config import SimConfig
from slam.sim.movers import Mover, place_movers

CLASS_NAMES = ("none", "ground", "vegetation", "panel", "pole", "rail", "fence", "dynamic")
NONE, GROUND, VEGETATION, PANEL, POLE, RAIL, FENCE, DYNAMIC = range(len(CLASS_NAMES))

# Vegetation per level: canopy height in corridors (m), density at the ground (1/m), shade factor
VEGETATION_LEVELS = {
    "none": (0.0, 0.0, 1.0),
    "low": (0.13, 10.0, 0.7),
    "high": (1.2, 4.0, 0.45),
}


@dataclass
class Row:
    """One row of tables: a shared panel slope, each table's base line along x, poles on two
    lines. A table's base line is the straight line that fits the ground along its centre line
    best: its panel, rails and pole tops rise with the terrain along the table."""

    y: float  # centre line
    y_low: float  # south (low) edge
    y_high: float  # north (high) edge
    table_x0: np.ndarray  # start of each table along x
    table_x1: np.ndarray
    table_base: np.ndarray  # height of each table's base line at the table's centre
    table_grade: np.ndarray  # its slope along x (dz/dx)
    trend: tuple[float, float]  # the row's base line: height at x = 0 and grade, fitted to all
    pole_lines: tuple[float, float]  # y of the front and back pole lines (and rails)
    pole_x: np.ndarray  # pole positions along x (same for both lines)
    pole_table: np.ndarray  # table index of each pole
    pole_ground: tuple[np.ndarray, np.ndarray]  # ground height at each pole, per line


class Scene:
    """Ground, tables with poles and rails, fence, vegetation fields and movers of one park."""

    def __init__(self, config: SimConfig) -> None:
        self.config = config
        park, ground = config.park, config.ground
        rng = np.random.default_rng([config.seed, 1])
        # Terrain: a mean slope plus a few long waves whose amplitudes add up to `undulation`.
        k = 4
        wavelengths = ground.wavelength * rng.uniform(0.7, 1.5, k)
        angles = rng.uniform(0, np.pi, k)
        self._wave_k = (2 * np.pi / wavelengths)[:, None] * np.c_[np.cos(angles), np.sin(angles)]
        amps = rng.uniform(0.5, 1.0, k)
        self._wave_a = ground.undulation * amps / amps.sum()
        self._wave_phase = rng.uniform(0, 2 * np.pi, k)
        # Vegetation texture: short waves (2-6 m) with random phases.
        self._veg_k = rng.uniform(2 * np.pi / 6, 2 * np.pi / 2, (6, 1)) * _unit_vectors(rng, 6)
        self._veg_phase = rng.uniform(0, 2 * np.pi, 6)

        self._build_roughness(rng)
        self.tilt = np.deg2rad(park.tilt_deg)
        half = park.panel_width * np.cos(self.tilt) / 2
        self.panel_rise = park.panel_width * np.sin(self.tilt)
        period = park.table_length + park.table_gap
        n_tables = max(1, int((park.row_length + park.table_gap) // period))
        x0 = np.arange(n_tables) * period
        x1 = x0 + park.table_length
        self.rows: list[Row] = []
        for r in range(park.rows):
            y = r * park.row_spacing
            base, grade = self._base_lines(x0, x1, y)
            lines = (y - 0.6 * half, y + 0.6 * half)
            per_table = max(2, int(np.ceil((park.table_length - 0.6) / park.pole_pitch)) + 1)
            px = np.concatenate(
                [np.linspace(a + 0.3, b - 0.3, per_table) for a, b in zip(x0, x1, strict=True)]
            )
            pt = np.repeat(np.arange(n_tables), per_table)
            grounds = tuple(self.height(np.c_[px, np.full(px.size, ly)]) for ly in lines)
            rise = grade * park.table_length / 2  # the base lines' ends fix the row's trend
            trend = _line_fit(np.r_[x0, x1], np.r_[base - rise, base + rise])
            self.rows.append(
                Row(y, y - half, y + half, x0, x1, base, grade, trend, lines, px, pt, grounds)
            )
        self.x_min, self.x_max = 0.0, float(x1[-1])
        # Highest point of any panel: rays above it can meet no table.
        half_length = park.table_length / 2
        self.panel_top = (
            max(
                float((r.table_base + np.abs(r.table_grade) * half_length).max()) for r in self.rows
            )
            + park.low_edge
            + self.panel_rise
            + 0.1
        )
        self.y_min, self.y_max = -half, (park.rows - 1) * park.row_spacing + half
        level = VEGETATION_LEVELS[config.vegetation.level]
        self.veg_height, self.veg_density, self.veg_shade = level
        self._build_vegetation_grid()
        self.movers: tuple[Mover, ...] = place_movers(config)

    def _base_lines(
        self, x0: np.ndarray, x1: np.ndarray, y: float, step: float = 0.5
    ) -> tuple[np.ndarray, np.ndarray]:
        """Height at the centre and grade of the line that fits the smooth ground along each
        table (x0..x1 at y) best, as the piles of a table on a slope are set."""
        u = np.linspace(-0.5, 0.5, max(3, int(np.ceil((x1[0] - x0[0]) / step)) + 1))
        x = (x0 + x1)[:, None] / 2 + u[None, :] * (x1 - x0)[:, None]
        h = self.height(np.stack([x, np.full(x.shape, y)], axis=-1), rough=False)
        base = h.mean(axis=1)
        grade = (h - base[:, None]) @ u / ((u @ u) * (x1 - x0))
        return base, grade

    def _build_roughness(self, rng: np.random.Generator, cell: float = 0.1) -> None:
        """Small-scale ground texture over the fenced area: smoothed noise on a grid, looked up
        bilinearly. Persistent, so that a scan matcher can lock onto it."""
        park, ground = self.config.park, self.config.ground
        self._rough = None
        if ground.roughness == 0:
            return
        m = park.fence_margin + 3.0
        x0, x1 = -m, park.row_length + m
        y0, y1 = -m - park.row_spacing, (park.rows - 1) * park.row_spacing + m + park.row_spacing
        nx, ny = int(np.ceil((x1 - x0) / cell)) + 2, int(np.ceil((y1 - y0) / cell)) + 2
        field = gaussian_filter(rng.normal(size=(nx, ny)), sigma=ground.roughness_scale / cell)
        field *= ground.roughness / max(float(field.std()), 1e-12)
        self._rough = (x0, y0, cell, field)

    @property
    def has_roughness(self) -> bool:
        return self._rough is not None

    def roughness(
        self, xy: np.ndarray, gradient: bool = True
    ) -> tuple[np.ndarray, np.ndarray | None]:
        """Height and gradient (..., 2) of the roughness at points (..., 2): the bilinear patch
        of the cell each point falls in; `gradient=False`: the height alone (gradient None)."""
        x0, y0, cell, grid = self._rough
        u = np.clip((xy[..., 0] - x0) / cell, 0, grid.shape[0] - 1.001)
        v = np.clip((xy[..., 1] - y0) / cell, 0, grid.shape[1] - 1.001)
        i, j = u.astype(np.intp), v.astype(np.intp)
        fu, fv = u - i, v - j
        h00, h10, h01, h11 = grid[i, j], grid[i + 1, j], grid[i, j + 1], grid[i + 1, j + 1]
        bottom = h00 + (h10 - h00) * fu
        top = h01 + (h11 - h01) * fu
        height = bottom + (top - bottom) * fv
        if not gradient:
            return height, None
        dx = ((h10 - h00) * (1 - fv) + (h11 - h01) * fv) / cell
        dy = (top - bottom) / cell
        return height, np.stack([dx, dy], axis=-1)

    def _build_vegetation_grid(self, cell: float = 0.2) -> None:
        """Canopy height and density on a grid over the fenced area: lookups are cheap per ray."""
        m = self.config.park.fence_margin + 1.0
        self._grid_origin = np.array([self.x_min - m, self.y_min - m])
        self._grid_cell = cell
        nx = int(np.ceil((self.x_max - self.x_min + 2 * m) / cell)) + 1
        ny = int(np.ceil((self.y_max - self.y_min + 2 * m) / cell)) + 1
        gx, gy = np.meshgrid(
            self._grid_origin[0] + cell * np.arange(nx),
            self._grid_origin[1] + cell * np.arange(ny),
            indexing="ij",
        )
        xy = np.stack([gx, gy], axis=-1)
        shade = 1 - (1 - self.veg_shade) * self.under_panel(xy)
        texture = 0.5 + 0.8 * np.mean(np.sin(xy @ self._veg_k.T + self._veg_phase), axis=-1)
        self._grid_canopy = self.veg_height * (0.55 + 0.45 * np.clip(texture, 0.0, 1.0)) * shade
        self._grid_density = self.veg_density * shade

    def _grid_index(self, xy: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        ij = np.rint((xy - self._grid_origin) / self._grid_cell).astype(np.intp)
        shape = self._grid_canopy.shape
        return np.clip(ij[..., 0], 0, shape[0] - 1), np.clip(ij[..., 1], 0, shape[1] - 1)

    # -- terrain ---------------------------------------------------------------------------------
    def height(self, xy: np.ndarray, rough: bool = True) -> np.ndarray:
        """Ground height at points (..., 2); `rough=False`: without the small-scale roughness
        (what a vehicle's wheels and suspension follow)."""
        return self._terrain(xy, rough, gradient=False)[0]

    def gradient(self, xy: np.ndarray, rough: bool = True) -> np.ndarray:
        """d height / d(x, y) at points (..., 2)."""
        return self.height_and_gradient(xy, rough)[1]

    def height_and_gradient(
        self, xy: np.ndarray, rough: bool = True
    ) -> tuple[np.ndarray, np.ndarray]:
        """Both at once (what Newton's method needs): slope, long waves and the roughness."""
        height, grad = self._terrain(xy, rough, gradient=True)
        assert grad is not None
        return height, grad

    def _terrain(
        self, xy: np.ndarray, rough: bool, gradient: bool
    ) -> tuple[np.ndarray, np.ndarray | None]:
        """The height, and the gradient only when asked for (the height alone costs half)."""
        g = self.config.ground
        phase = xy @ self._wave_k.T + self._wave_phase
        height = g.slope_x * xy[..., 0] + g.slope_y * xy[..., 1] + np.sin(phase) @ self._wave_a
        grad = None
        if gradient:
            grad = (np.cos(phase) * self._wave_a) @ self._wave_k
            grad[..., 0] += g.slope_x
            grad[..., 1] += g.slope_y
        if rough and self._rough is not None:
            r_height, r_grad = self.roughness(xy, gradient)
            height = height + r_height
            if grad is not None:
                grad = grad + r_grad
        return height, grad

    # -- panels ----------------------------------------------------------------------------------
    def base_z(self, row: Row, table: np.ndarray, x: np.ndarray) -> np.ndarray:
        """Height of a table's base line at `x`."""
        centre = (row.table_x0[table] + row.table_x1[table]) / 2
        return row.table_base[table] + row.table_grade[table] * (x - centre)

    def panel_z(self, row: Row, table: np.ndarray, x: np.ndarray, y: np.ndarray) -> np.ndarray:
        """Height of a table's panel surface at (x, y)."""
        rel = (y - row.y_low) * np.tan(self.tilt)
        return self.base_z(row, table, x) + self.config.park.low_edge + rel

    def panel_normals(self, row: Row, table: np.ndarray) -> np.ndarray:
        """Up-facing unit normals (N, 3) of tables' panels: tilted towards the south, and
        along x with each table's grade."""
        grade = row.table_grade[table]
        n = np.c_[-grade, np.full(grade.shape, -np.tan(self.tilt)), np.ones(grade.shape)]
        return n / np.linalg.norm(n, axis=1, keepdims=True)

    def under_panel(self, xy: np.ndarray) -> np.ndarray:
        """1 under a panel, 0 in a corridor, smooth in between (0.3 m)."""
        s = self.config.park.row_spacing
        dy = np.abs((xy[..., 1] + s / 2) % s - s / 2)  # distance to the nearest row centre line
        half = self.config.park.panel_width * np.cos(self.tilt) / 2
        inside_x = (xy[..., 0] > self.x_min) & (xy[..., 0] < self.x_max)
        return np.clip((half + 0.15 - dy) / 0.3, 0, 1) * inside_x

    # -- vegetation ------------------------------------------------------------------------------
    def canopy(self, xy: np.ndarray, t: float) -> np.ndarray:
        """Vegetation height above ground at points (..., 2) and time t (sways a little).

        Thinner in the shade under the panels, clumpy (0.2 m cells, 2-6 m texture).
        """
        if self.veg_height == 0:
            return np.zeros(xy.shape[:-1])
        i, j = self._grid_index(xy)
        sway = 1 + self.config.vegetation.sway * np.sin(
            2 * np.pi * 0.7 * t + 0.9 * i * self._grid_cell
        )
        return self._grid_canopy[i, j] * sway

    def calm_canopy(self, xy: np.ndarray) -> np.ndarray:
        """Vegetation height above ground at points (..., 2) without the sway: the truth a
        vegetation-height map is scored against."""
        if self.veg_height == 0:
            return np.zeros(xy.shape[:-1])
        i, j = self._grid_index(xy)
        return self._grid_canopy[i, j]

    def density(self, xy: np.ndarray) -> np.ndarray:
        """Vegetation density at the ground (1/m of path): denser in corridors than in the shade."""
        i, j = self._grid_index(xy)
        return self._grid_density[i, j]


def _line_fit(x: np.ndarray, z: np.ndarray) -> tuple[float, float]:
    """Least-squares line z = a + b x: (a, b)."""
    b, a = np.polyfit(x, z, 1)
    return float(a), float(b)


def _unit_vectors(rng: np.random.Generator, n: int) -> np.ndarray:
    a = rng.uniform(0, np.pi, n)
    return np.c_[np.cos(a), np.sin(a)]
