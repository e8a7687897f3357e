"""APE and RPE exactly as evo defines them, computed through evo's own API (evo is imported,
never vendored: it is GPL-3)."""

from __future__ import annotations

import copy

import numpy as np
from evo.core import metrics as evo_metrics
from evo.core.trajectory import PoseTrajectory3D
from evo.core.units import Unit

from slam.geometry.trajectory import Trajectory

STATS = ("rmse", "mean", "median", "std", "min", "max", "sse")


def to_evo(traj: Trajectory) -> PoseTrajectory3D:
    """An evo trajectory; identity orientations where ours has none."""
    if traj.orientations is not None:
        xyzw = traj.orientations.as_quat()
        wxyz = np.c_[xyzw[:, 3], xyzw[:, :3]]
    else:
        wxyz = np.tile([1.0, 0.0, 0.0, 0.0], (len(traj), 1))
    return PoseTrajectory3D(
        positions_xyz=traj.positions, orientations_quat_wxyz=wxyz, timestamps=traj.stamps
    )


def _stats(metric: evo_metrics.PE) -> dict[str, float]:
    return {k: float(v) for k, v in metric.get_all_statistics().items() if k in STATS}


def ape(est: Trajectory, ref: Trajectory, align_se3: bool = False) -> dict[str, float]:
    """Translation APE of an associated estimate (evo_ape with `-a` when align_se3)."""
    e, r = to_evo(est), to_evo(ref)
    if align_se3:
        e = copy.deepcopy(e)
        e.align(r, correct_scale=False)
    metric = evo_metrics.APE(evo_metrics.PoseRelation.translation_part)
    metric.process_data((r, e))
    return _stats(metric)


def rpe(
    est: Trajectory,
    ref: Trajectory,
    delta: float = 1.0,
    unit: str = "frames",
    all_pairs: bool = False,
) -> dict[str, float] | None:
    """Translation RPE of an associated estimate (evo_rpe --delta, --delta_unit f|m); None where
    the reference has no orientation (relative poses are undefined)."""
    if ref.orientations is None or est.orientations is None:
        return None
    units = {"frames": Unit.frames, "m": Unit.meters, "deg": Unit.degrees, "rad": Unit.radians}
    metric = evo_metrics.RPE(
        evo_metrics.PoseRelation.translation_part,
        delta=delta,
        delta_unit=units[unit],
        all_pairs=all_pairs,
    )
    metric.process_data((to_evo(ref), to_evo(est)))
    return _stats(metric) | {"delta": delta, "delta_unit": unit}
