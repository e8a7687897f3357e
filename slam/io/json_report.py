"""Reports as strict JSON: numpy values as plain numbers, NaN and infinities as null (which
`json.dumps` would write as the non-JSON NaN and Infinity)."""

from __future__ import annotations

import json
import math
from pathlib import Path
from typing import Any

import numpy as np

from slam.io.atomic import atomic_path


def plain(value: Any) -> Any:
    """`value` with numpy types, tuples and non-finite floats made JSON's own."""
    if isinstance(value, dict):
        return {str(k): plain(v) for k, v in value.items()}
    if isinstance(value, (list, tuple)):
        return [plain(v) for v in value]
    if isinstance(value, np.ndarray):
        return plain(value.tolist())
    if isinstance(value, np.generic):
        value = value.item()
    if isinstance(value, float) and not math.isfinite(value):
        return None
    if isinstance(value, Path):
        return str(value)
    return value


def write_json(path: Path, data: Any) -> None:
    with atomic_path(path) as tmp:
        tmp.write_text(json.dumps(plain(data), indent=2, allow_nan=False))
