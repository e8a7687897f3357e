"""The map as a binary little-endian PLY: float32 x, y, z and intensity, the layout Open3D, CloudCompare
and PDAL all read. Coordinates are local (metres from the map origin), so float32 keeps
sub-centimetre precision over several kilometres.

Written here, not by Open3D's `o3d.t.io.write_point_cloud`: that writes the same vertex records
byte for byte, but takes 0.29 s for 2e6 points where this takes 0.05 s, refuses a map with no
points, and has no place for the header's frame comment."""

from __future__ import annotations

from pathlib import Path

import numpy as np

from slam.errors import SlamError
from slam.io.atomic import atomic_path

_FORMAT = "binary_little_endian 1.0"
# PLY's scalar type names, the classic and the sized spelling, as little-endian numpy types.
_TYPES = {
    **dict.fromkeys(("char", "int8"), "i1"),
    **dict.fromkeys(("uchar", "uint8"), "u1"),
    **dict.fromkeys(("short", "int16"), "<i2"),
    **dict.fromkeys(("ushort", "uint16"), "<u2"),
    **dict.fromkeys(("int", "int32"), "<i4"),
    **dict.fromkeys(("uint", "uint32"), "<u4"),
    **dict.fromkeys(("float", "float32"), "<f4"),
    **dict.fromkeys(("double", "float64"), "<f8"),
}


def write_map_ply(path: Path, points: np.ndarray, intensity: np.ndarray | None) -> None:
    """Write `points` (N, 3) and, when given, one intensity per point."""
    points = np.asarray(points).reshape(-1, 3)
    fields = [("x", "<f4"), ("y", "<f4"), ("z", "<f4")]
    if intensity is not None:
        intensity = np.asarray(intensity).ravel()
        if intensity.size != len(points):
            raise ValueError(f"{intensity.size} intensities for {len(points)} points")
        fields.append(("intensity", "<f4"))
    vertices = np.empty(len(points), dtype=fields)
    for d, name in enumerate("xyz"):
        vertices[name] = points[:, d]
    if intensity is not None:
        vertices["intensity"] = intensity
    header = [
        "ply",
        f"format {_FORMAT}",
        "comment solarslam map, local frame, metres",
        f"element vertex {len(points)}",
        *(f"property float {name}" for name, _ in fields),
        "end_header",
    ]
    with atomic_path(path) as tmp, open(tmp, "wb") as f:
        f.write(("\n".join(header) + "\n").encode("ascii"))
        vertices.tofile(f)


def read_map_ply(path: Path) -> tuple[np.ndarray, np.ndarray | None]:
    """Points (N, 3) float64 and the intensity (N,) if the file has one, from a binary
    little-endian PLY whose first element is the vertices with scalar properties."""
    path = Path(path)
    with open(path, "rb") as f:
        count, dtype = _read_header(f, path)
        vertices = np.fromfile(f, dtype=dtype, count=count)
    if vertices.size != count:
        raise SlamError(f"{path}: truncated PLY, {vertices.size} of {count} vertices")
    if not {"x", "y", "z"} <= set(dtype.names):
        raise SlamError(f"{path}: PLY vertices have no x, y, z")
    points = np.column_stack([vertices[name].astype(np.float64) for name in "xyz"])
    intensity = vertices["intensity"].astype(np.float64) if "intensity" in dtype.names else None
    return points, intensity


def _read_header(f, path: Path) -> tuple[int, np.dtype]:
    """Vertex count and record layout; the file is left at the first vertex."""

    def line() -> list[str]:
        raw = f.readline(1024)
        if not raw.endswith(b"\n"):
            raise SlamError(f"{path}: not a PLY file (no complete header)")
        return raw.decode("ascii", errors="replace").split()

    if line() != ["ply"]:
        raise SlamError(f"{path}: not a PLY file")
    words = line()
    if words[:1] != ["format"] or " ".join(words[1:]) != _FORMAT:
        raise SlamError(f"{path}: PLY {' '.join(words)}, expected format {_FORMAT}")
    count, fields, element = None, [], None
    while (words := line()) != ["end_header"]:
        if words[:1] == ["element"] and len(words) == 3:
            element = words[1]
            if count is None:
                if element != "vertex":
                    raise SlamError(f"{path}: PLY's first element is {element}, not vertex")
                count = int(words[2])
        elif words[:1] == ["property"] and element == "vertex":
            if len(words) != 3 or words[1] not in _TYPES:
                raise SlamError(f"{path}: unsupported vertex property {' '.join(words[1:])}")
            fields.append((words[2], _TYPES[words[1]]))
    if count is None:
        raise SlamError(f"{path}: PLY has no vertex element")
    return count, np.dtype(fields)
