"""Each point's true class, as the simulator and SemanticKITTI record it: what the oracle filter
drops and what a chain is scored against."""

from __future__ import annotations

from pathlib import Path

import numpy as np

from slam.errors import SlamError

# SemanticKITTI label ids (lower 16 bits of a .label entry).
SEMANTIC_KITTI = {"ground": (40, 44, 48, 49, 60, 72), "vegetation": (70, 71)}


def simulator_labels(path: Path) -> tuple[np.ndarray, tuple[str, ...], np.ndarray]:
    """labels.npz of `slam simulate`: (scans × points) classes in cloud order, class names, and
    each scan's header stamp."""
    try:
        data = np.load(path)
        return data["labels"], tuple(str(n) for n in data["class_names"]), data["stamps"]
    except (OSError, KeyError, ValueError) as exc:
        raise SlamError(f"{path}: not a simulator labels.npz ({exc})") from exc


def semantic_kitti_classes(raw: np.ndarray) -> np.ndarray:
    """SemanticKITTI .label entries to 0 other, 1 ground, 2 vegetation."""
    semantic = raw & 0xFFFF
    out = np.zeros(raw.shape, np.uint8)
    out[np.isin(semantic, SEMANTIC_KITTI["ground"])] = 1
    out[np.isin(semantic, SEMANTIC_KITTI["vegetation"])] = 2
    return out
