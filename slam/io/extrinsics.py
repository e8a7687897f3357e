"""The sensors' mounting for a run: the IMU's pose and the GNSS antenna in the LiDAR frame.

Each comes from the first of: the config, the bag's /tf_static (or /tf), a simulator's
meta.json, the default (aligned, at the LiDAR origin). run.json says which, and warns where a
config contradicts the bag's transforms.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
from scipy.spatial.transform import Rotation

from slam.config import SlamConfig
from slam.config.input import IDENTITY_ROTATION, InputConfig
from slam.io.bag_source import BagSource
from slam.io.bag_tf import BagMounting, read_bag_mounting
from slam.io.open_source import open_source
from slam.io.tf_tree import TfChainError
from slam.sim.meta import simulator_meta

MAX_ANGLE_DEG = 5.0  # a config this far from the bag's transforms is warned about
MAX_SHIFT_M = 0.05
ZERO = (0.0, 0.0, 0.0)


@dataclass
class Extrinsic:
    """One mounting value and where it came from: config, tf_static, tf, meta.json or default."""

    value: tuple[float, ...]
    source: str


@dataclass
class Extrinsics:
    imu_rotation: Extrinsic
    imu_translation: Extrinsic
    lever_arm: Extrinsic
    frames: dict[str, str] = field(default_factory=dict)
    warnings: list[str] = field(default_factory=list)

    def report(self) -> dict[str, Any]:
        """run.json's `extrinsics`."""
        entries = {
            "imu_rotation": self.imu_rotation,
            "imu_translation": self.imu_translation,
            "lever_arm": self.lever_arm,
        }
        return {
            **{k: {"value": list(e.value), "source": e.source} for k, e in entries.items()},
            "frames": self.frames,
        }


def resolve_extrinsics(config: SlamConfig, paths: list[Path]) -> Extrinsics:
    """Fill input.imu_rotation, imu.translation and gnss.lever_arm where the config leaves them
    null; the bag's transforms are read from /tf_static and the first /tf messages only."""
    mounting = _bag_mounting(config, paths)
    meta = simulator_meta(paths[0]) or {}
    warnings: list[str] = []
    imu_pose, imu_source = _tf_pose(mounting, "imu", warnings)
    gnss_pose, gnss_source = _tf_pose(mounting, "gnss", warnings)
    tf_rotation = _xyzw(imu_pose) if imu_pose is not None else None
    rotation = _choose(
        ("input.imu_rotation", config.input.imu_rotation),
        (imu_source, tf_rotation),
        ("meta.json", meta.get("imu_rotation")),
        IDENTITY_ROTATION,
        warnings,
    )
    translation = _choose(
        ("imu.translation", config.imu.translation),
        (imu_source, tuple(imu_pose[:3, 3]) if imu_pose is not None else None),
        ("meta.json", meta.get("imu_offset")),
        ZERO,
        warnings,
    )
    lever = _choose(
        ("gnss.lever_arm", config.gnss.lever_arm),
        (gnss_source, tuple(gnss_pose[:3, 3]) if gnss_pose is not None else None),
        ("meta.json", meta.get("lever_arm")),
        ZERO,
        warnings,
    )
    config.input.imu_rotation = rotation.value  # type: ignore[assignment]
    config.imu.translation = translation.value  # type: ignore[assignment]
    config.gnss.lever_arm = lever.value  # type: ignore[assignment]
    frames = {
        ("lidar" if kind == "scan" else kind): name
        for kind, name in (mounting.frames.items() if mounting is not None else ())
    }
    return Extrinsics(rotation, translation, lever, frames, warnings)


def mounted_input(config: InputConfig, paths: list[Path]) -> InputConfig:
    """The input config with input.imu_rotation taken from the bag where it is null, for the
    commands that level filters by the IMU's gravity without mapping (`slam filter`,
    `slam score-filter`)."""
    full = SlamConfig(input=config)
    resolve_extrinsics(full, paths)
    return full.input


def _bag_mounting(config: SlamConfig, paths: list[Path]) -> BagMounting | None:
    """The bag's transforms and sensor frames; None for a KITTI drive."""
    if not isinstance(open_source(paths, config.input), BagSource):
        return None
    return read_bag_mounting(paths, config.input)


def _tf_pose(
    mounting: BagMounting | None, kind: str, warnings: list[str]
) -> tuple[np.ndarray | None, str]:
    """The pose of the `kind` sensor's frame in the LiDAR frame from the bag's transforms and the
    topic it came from (tf_static or tf); None where the bag has no transforms or its messages
    share the LiDAR's frame. A tree that does not join the frames is one warning."""
    if mounting is None or not mounting.tree:
        return None, ""
    lidar, frame = mounting.frames.get("scan"), mounting.frames.get(kind)  # type: ignore[call-overload]
    if not lidar or not frame or frame == lidar:
        return None, ""
    try:
        pose, topics = mounting.tree.pose(lidar, frame)
    except TfChainError as exc:
        what = "input.imu_rotation and imu.translation" if kind == "imu" else "gnss.lever_arm"
        warnings.append(f"the bag's transforms: {exc}; {what} not taken from them")
        return None, ""
    return pose, "tf" if "/tf" in topics else "tf_static"


def _choose(
    configured: tuple[str, Any],
    from_tf: tuple[str, Any],
    from_meta: tuple[str, Any],
    default: tuple[float, ...],
    warnings: list[str],
) -> Extrinsic:
    """The config's value, else the bag's transforms', else meta.json's, else the default; a
    config that contradicts the transforms is warned about (the config wins)."""
    key, value = configured
    tf_source, tf_value = from_tf
    if value is not None:
        if tf_value is not None and (gap := _disagreement(value, tf_value)):
            warnings.append(
                f"{key} {_fmt(value)} is {gap} from the bag's /{tf_source} {_fmt(tf_value)}; "
                "the config's value is used"
            )
        return Extrinsic(tuple(float(v) for v in value), "config")
    if tf_value is not None:  # rounded: a chain of transforms leaves 1e-17s
        return Extrinsic(tuple(round(float(v), 9) for v in tf_value), tf_source)
    if from_meta[1] is not None:
        return Extrinsic(tuple(float(v) for v in from_meta[1]), "meta.json")
    return Extrinsic(default, "default")


def _disagreement(a: tuple[float, ...], b: tuple[float, ...]) -> str:
    """How far two quaternions (degrees) or two positions (m) are apart, if beyond the limits."""
    if len(a) == 4:
        angle = np.degrees((Rotation.from_quat(a).inv() * Rotation.from_quat(b)).magnitude())
        return f"{angle:.1f}°" if angle > MAX_ANGLE_DEG else ""
    shift = float(np.linalg.norm(np.subtract(a, b)))
    return f"{shift:.3f} m" if shift > MAX_SHIFT_M else ""


def _xyzw(pose: np.ndarray) -> tuple[float, float, float, float]:
    q = Rotation.from_matrix(pose[:3, :3]).as_quat()
    return (float(q[0]), float(q[1]), float(q[2]), float(q[3]))


def _fmt(values: tuple[float, ...]) -> str:
    return "[" + ", ".join(f"{v:.3g}" for v in values) + "]"
