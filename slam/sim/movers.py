"""People and a second mower moving through the park: where each is at any time.

Each mover loops a stadium: out along one side of a centre line, a half circle at the end, back
along the other side. Walkers keep to the side of the corridors the drive uses (between its path
and the panel edges) or walk the headlands; vehicles drive the corridors the drive leaves free, then the
headlands. Everything follows from the config and its seed.
"""

from __future__ import annotations

from dataclasses import asdict, dataclass
from typing import Any, Literal

import numpy as np

from slam.sim.config import SimConfig
from slam.sim.drives import corridor_y

WALKER_RADIUS = 0.175  # m: a person about 0.35 m wide
WALKER_HEIGHT = 1.7
VEHICLE_SIZE = (1.2, 0.9, 0.9)  # m: length, width, height of the mower's body
MAST_RADIUS = 0.03
MAST_TOP = 1.6  # m above ground
MAST_BACK = 0.4  # m behind the body's centre
EGO_HALF_WIDTH = 0.5  # m: the drive's own mower, which walkers keep clear of


@dataclass(frozen=True)
class Route:
    """A stadium around the segment start-end: legs `radius` to either side, half circles at the
    ends. Walked with the centre line on the left going out."""

    start: tuple[float, float]
    end: tuple[float, float]
    radius: float

    @property
    def leg(self) -> float:
        return float(np.hypot(self.end[0] - self.start[0], self.end[1] - self.start[1]))

    @property
    def length(self) -> float:
        return 2 * self.leg + 2 * np.pi * self.radius

    def at(self, s: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Positions (N, 2) and headings at distances s along the loop (any s: it repeats)."""
        a, b = np.asarray(self.start), np.asarray(self.end)
        u = (b - a) / max(self.leg, 1e-9)
        n = np.array([-u[1], u[0]])
        r, leg = self.radius, self.leg
        s = np.mod(np.asarray(s, dtype=np.float64), self.length)
        h0 = np.arctan2(u[1], u[0])
        out_leg = s < leg
        far_turn = ~out_leg & (s < leg + np.pi * r)
        back_leg = ~out_leg & ~far_turn & (s < 2 * leg + np.pi * r)
        near_turn = ~(out_leg | far_turn | back_leg)
        pos = np.zeros((s.size, 2))
        heading = np.zeros(s.size)
        pos[out_leg] = a - n * r + u * s[out_leg, None]
        heading[out_leg] = h0
        theta = (s[far_turn] - leg) / r
        pos[far_turn] = b + r * (-n * np.cos(theta)[:, None] + u * np.sin(theta)[:, None])
        heading[far_turn] = h0 + theta
        pos[back_leg] = b + n * r - u * (s[back_leg, None] - leg - np.pi * r)
        heading[back_leg] = h0 + np.pi
        theta = (s[near_turn] - 2 * leg - np.pi * r) / r
        pos[near_turn] = a + r * (n * np.cos(theta)[:, None] - u * np.sin(theta)[:, None])
        heading[near_turn] = h0 + np.pi + theta
        return pos, heading


@dataclass(frozen=True)
class Mover:
    """A walker or vehicle going round its route at constant speed, swaying sideways: a gait sway
    in time and a slow meander along the way."""

    kind: Literal["walker", "vehicle"]
    route: Route
    speed: float  # m/s
    phase: float  # m along the route at time 0
    sway: float  # m, amplitude of the gait sway
    sway_hz: float
    sway_phase: float
    meander: float  # m, amplitude of the slow meander
    meander_wavelength: float  # m of travel
    meander_phase: float

    def pose(self, t: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Ground positions (N, 2) and headings at times t."""
        t = np.atleast_1d(np.asarray(t, dtype=np.float64))
        s = self.phase + self.speed * t
        centre, heading = self.route.at(s)
        k = 2 * np.pi / self.meander_wavelength
        w = 2 * np.pi * self.sway_hz
        offset = self.sway * np.sin(w * t + self.sway_phase) + self.meander * np.sin(
            k * s + self.meander_phase
        )
        slope = (self.sway * w / self.speed) * np.cos(w * t + self.sway_phase) + (
            self.meander * k
        ) * np.cos(k * s + self.meander_phase)  # d offset / d s
        left = np.c_[-np.sin(heading), np.cos(heading)]
        return centre + offset[:, None] * left, heading + np.arctan(slope)

    def as_dict(self) -> dict[str, Any]:
        return asdict(self)


def driven_corridors(config: SimConfig) -> list[int]:
    """The corridors the drive goes down."""
    drive = config.drive
    n = drive.corridors if drive.scenario == "serpentine" else 1
    return list(range(drive.corridor, drive.corridor + n))


def _free_half_width(config: SimConfig) -> float:
    """m from a corridor's centre line to the panel edges on either side: walkers and mast stand
    taller than the panels, so the corridor ends there for them."""
    park = config.park
    return park.row_spacing / 2 - park.panel_width * np.cos(np.deg2rad(park.tilt_deg)) / 2


def _headland_route(config: SimConfig, west: bool, lane: float, radius: float) -> Route:
    """Across the row ends, `lane` of the way from the rows to the fence: beyond the drive's
    turns, inside the fence."""
    park = config.park
    x = -lane * park.fence_margin if west else park.row_length + lane * park.fence_margin
    y0, y1 = -park.row_spacing / 2, (park.rows - 0.5) * park.row_spacing
    return Route((x, y0), (x, y1), radius)


def _walker(config: SimConfig, i: int, rng: np.random.Generator) -> Mover:
    """Every third walker crosses a headland; the others walk a stretch of a driven corridor,
    between the drive's path and the panel edges, on alternating sides."""
    park = config.park
    if i % 3 == 2:
        route = _headland_route(config, bool(rng.random() < 0.5), 0.72, 0.2)
    else:
        corridor = int(rng.choice(driven_corridors(config)))
        edge = _free_half_width(config)
        lane = (EGO_HALF_WIDTH + edge) / 2
        radius = float(np.clip((edge - EGO_HALF_WIDTH) / 2 - WALKER_RADIUS, 0.05, 0.3))
        side = 1 if (i - i // 3) % 2 == 0 else -1  # alternating among the corridor walkers
        y = float(corridor_y(config, corridor) + side * lane)
        length = rng.uniform(0.4, 1.0) * park.row_length
        x0 = rng.uniform(0.0, park.row_length - length)
        route = Route((x0, y), (x0 + length, y), radius)
    return Mover(
        "walker",
        route,
        config.movers.walker_speed,
        float(rng.uniform(0, route.length)),
        0.03,
        0.9,
        float(rng.uniform(0, 2 * np.pi)),
        0.06,
        8.0,
        float(rng.uniform(0, 2 * np.pi)),
    )


def _vehicle(config: SimConfig, j: int, rng: np.random.Generator) -> Mover:
    """Vehicle j takes the j-th free corridor nearest the drive (along the whole row, turning in
    the headlands), or, when none is left, a headland."""
    park, driven = config.park, driven_corridors(config)
    free = sorted(
        (c for c in range(park.rows - 1) if c not in driven),
        key=lambda c: min(abs(c - d) for d in driven),
    )
    if j < len(free):
        edge = _free_half_width(config)
        radius = float(np.clip(edge - VEHICLE_SIZE[1] / 2 - 0.2, 0.1, 0.7))
        y = corridor_y(config, free[j])
        route = Route((-2.0, y), (park.row_length + 2.0, y), radius)
    else:
        route = _headland_route(config, (j - len(free)) % 2 == 0, 0.86, 0.5)
    return Mover(
        "vehicle",
        route,
        config.movers.vehicle_speed,
        float(rng.uniform(0, route.length)),
        0.0,
        1.0,
        0.0,
        0.05,
        7.0,
        float(rng.uniform(0, 2 * np.pi)),
    )


def place_movers(config: SimConfig) -> tuple[Mover, ...]:
    """The config's walkers, then its vehicles, from a random stream of their own."""
    rng = np.random.default_rng([config.seed, 11])
    walkers = [_walker(config, i, rng) for i in range(config.movers.walkers)]
    vehicles = [_vehicle(config, j, rng) for j in range(config.movers.vehicles)]
    return tuple(walkers + vehicles)
