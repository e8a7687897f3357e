"""The map as a binary little-endian PLY: float32 x, y, z and intensity, and where known a float64
`time` (the stamp, in seconds, of the scan that first saw the point), the layout Open3D,
CloudCompare and PDAL all read. Coordinates are local (metres from the map origin), so float32 keeps
sub-centimetre precision over several kilometres.

Written here, not by Open3D's `o3d.t.io.write_point_cloud`: that writes the same vertex records
byte for byte, but takes 0.29 s for 2e6 points where this takes 0.05 s, refuses a map with no
points, and has no place for the header's frame comment."""

from __future__ import annotations

from collections.abc import Iterable, Iterator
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


def write_map_ply(
    path: Path,
    points: np.ndarray,
    intensity: np.ndarray | None,
    time: np.ndarray | None = None,
) -> None:
    """Write `points` (N, 3) and, when given, one intensity and one stamp (s) per point."""
    points = np.asarray(points).reshape(-1, 3)
    columns = {"intensity": intensity, "time": time}
    for name, values in columns.items():
        if values is not None and np.asarray(values).size != len(points):
            raise ValueError(f"{np.asarray(values).size} {name} values for {len(points)} points")
    vertices = np.empty(len(points), dtype=map_ply_dtype(intensity is not None, time is not None))
    for d, name in enumerate("xyz"):
        vertices[name] = points[:, d]
    for name, values in columns.items():
        if values is not None:
            vertices[name] = np.asarray(values).ravel()
    write_map_ply_chunks(path, len(points), vertices.dtype, [vertices])


def map_ply_dtype(intensity: bool, time: bool) -> np.dtype:
    """The vertex record of a map: x, y, z, then intensity and time where the map has them."""
    fields = [("x", "<f4"), ("y", "<f4"), ("z", "<f4")]
    return np.dtype(fields + [("intensity", "<f4")] * intensity + [("time", "<f8")] * time)


def write_map_ply_chunks(
    path: Path, count: int, dtype: np.dtype, chunks: Iterable[np.ndarray]
) -> None:
    """Write `count` vertices of record `dtype` (`map_ply_dtype`), given in chunks, so that a map
    larger than memory can be written."""
    header = [
        "ply",
        f"format {_FORMAT}",
        "comment solarslam map, local frame, metres",
        f"element vertex {count}",
        *(
            f"property {'double' if dtype[name] == np.dtype('<f8') else 'float'} {name}"
            for name in dtype.names
        ),
        "end_header",
    ]
    written = 0
    with atomic_path(path) as tmp, open(tmp, "wb") as f:
        f.write(("\n".join(header) + "\n").encode("ascii"))
        for chunk in chunks:
            np.ascontiguousarray(chunk, dtype=dtype).tofile(f)
            written += len(chunk)
        if written != count:
            raise ValueError(f"{written} vertices written, {count} announced")


def read_map_ply(path: Path) -> tuple[np.ndarray, np.ndarray | None]:
    """Points (N, 3) float64 and the intensity (N,) if the file has one, from a binary
    little-endian PLY whose first element is the vertices with scalar properties."""
    path = Path(path)
    with open(path, "rb") as f:
        count, dtype = _read_header(f, path)
        vertices = np.fromfile(f, dtype=dtype, count=count)
    if vertices.size != count:
        raise SlamError(f"{path}: truncated PLY, {vertices.size} of {count} vertices")
    return _columns(vertices, path)


def _columns(vertices: np.ndarray, path: Path) -> tuple[np.ndarray, np.ndarray | None]:
    names = vertices.dtype.names or ()
    if not {"x", "y", "z"} <= set(names):
        raise SlamError(f"{path}: PLY vertices have no x, y, z")
    points = np.column_stack([vertices[name].astype(np.float64) for name in "xyz"])
    intensity = vertices["intensity"].astype(np.float64) if "intensity" in names else None
    return points, intensity


def map_ply_count(path: Path) -> int:
    """The number of vertices the header of the PLY at `path` announces."""
    with open(path, "rb") as f:
        return _read_header(f, Path(path))[0]


def read_map_ply_chunks(
    path: Path, chunk: int
) -> Iterator[tuple[np.ndarray, np.ndarray | None, np.ndarray | None]]:
    """The vertices `chunk` at a time, as (points (n, 3), intensity or None, time or None), so
    that a map larger than memory can be streamed."""
    path = Path(path)
    with open(path, "rb") as f:
        count, dtype = _read_header(f, path)
        done = 0
        while done < count:
            vertices = np.fromfile(f, dtype=dtype, count=min(chunk, count - done))
            if vertices.size == 0:
                raise SlamError(f"{path}: truncated PLY, {done} of {count} vertices")
            done += vertices.size
            points, intensity = _columns(vertices, path)
            time = vertices["time"].astype(np.float64) if "time" in dtype.names else None
            yield points, intensity, time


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
