"""A loop closure found between two submap anchors, or why a candidate was rejected."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

INCONSISTENT = "inconsistent with the graph"  # found after the solve (consistency)
REASONS = (
    "registration failed",
    "no overlap",
    "low fitness",
    "high rmse",
    "beyond uncertainty",
    "ambiguous (aliasing)",
    INCONSISTENT,
)


@dataclass
class LoopClosure:
    i: int  # target anchor node
    j: int  # query anchor node
    relative: np.ndarray  # 4x4: node j in node i's frame, as registered
    fitness: float
    overlap: float
    rmse: float
    shift: float  # m: registered position of j against the estimate's, in i's frame
    mahalanobis: float  # of the correction (yaw, translation), in sigmas of the innovation
    information: np.ndarray | None = None  # 6x6 over j's own frame; None: the configured sigmas


@dataclass
class LoopRejection:
    i: int
    j: int
    reason: str  # one of REASONS
    fitness: float = float("nan")
    overlap: float = float("nan")
    rmse: float = float("nan")
    shift: float = float("nan")
    mahalanobis: float = float("nan")
    rival_fitness: float = float("nan")  # the ambiguous runner-up's
    rival_shift: float = float("nan")  # m: its distance from the best solution
    residual: float = float("nan")  # sigmas off the solution with every closure (inconsistent)
    relative: np.ndarray | None = None  # 4x4: the best solution, when registration ran
