"""PointCloud2 layout handling: any field layout to a numpy structured view, and back.

Works on the message objects that `rosbags` deserializes (ROS1 and ROS2 alike); no per-point Python.
"""

from __future__ import annotations

import functools
from dataclasses import dataclass
from typing import Any

import numpy as np

from slam.errors import SlamError

# sensor_msgs/PointField datatypes, little-endian numpy codes.
DATATYPES: dict[int, str] = {1: "i1", 2: "u1", 3: "i2", 4: "u2", 5: "i4", 6: "u4", 7: "f4", 8: "f8"}
DATATYPE_OF_CODE: dict[str, int] = {code: datatype for datatype, code in DATATYPES.items()}


@dataclass(frozen=True)
class CloudField:
    """One `sensor_msgs/PointField`, detached from any typestore."""

    name: str
    offset: int
    datatype: int
    count: int = 1

    @property
    def is_integer(self) -> bool:
        return self.datatype <= 6


def cloud_fields(msg: Any) -> list[CloudField]:
    """The fields of a PointCloud2 message as plain records."""
    return [CloudField(f.name, int(f.offset), int(f.datatype), int(f.count)) for f in msg.fields]


def cloud_dtype(fields: list[CloudField], point_step: int, where: str) -> np.dtype:
    """A structured dtype with the fields at their offsets and `itemsize == point_step`."""
    try:
        return _cloud_dtype(tuple(fields), point_step)
    except ValueError as exc:
        raise SlamError(f"{where}: {exc}") from None


@functools.lru_cache(maxsize=64)
def _cloud_dtype(fields: tuple[CloudField, ...], point_step: int) -> np.dtype:
    """Cached: every cloud of a topic has the same layout."""
    names: list[str] = []
    formats: list[Any] = []
    offsets: list[int] = []
    for f in fields:
        if f.datatype not in DATATYPES:
            raise ValueError(f"field '{f.name}' has unknown PointField datatype {f.datatype}")
        if f.name in names:
            continue  # a repeated name cannot be addressed; the first one wins
        code = "<" + DATATYPES[f.datatype]
        size = np.dtype(code).itemsize * max(f.count, 1)
        if f.offset < 0 or f.offset + size > point_step:
            raise ValueError(
                f"field '{f.name}' (offset {f.offset}, {size} bytes) does not fit in point_step {point_step}"
            )
        names.append(f.name)
        formats.append(code if f.count <= 1 else (code, (f.count,)))
        offsets.append(f.offset)
    return np.dtype(
        {"names": names, "formats": formats, "offsets": offsets, "itemsize": point_step}
    )


def point_bytes(msg: Any, where: str) -> np.ndarray:
    """The raw bytes of every point, shape (N, point_step), row-major for organized clouds.

    Row padding (`row_step > width * point_step`) is skipped by striding; a copy is made only then.
    """
    if msg.is_bigendian:
        raise SlamError(f"{where}: big-endian point clouds are not supported")
    step, width, height, row_step = (
        int(msg.point_step),
        int(msg.width),
        int(msg.height),
        int(msg.row_step),
    )
    data = np.asarray(msg.data, dtype=np.uint8)
    if width == 0 or height == 0 or step == 0:
        return np.zeros((0, step), dtype=np.uint8)
    if row_step < width * step:
        raise SlamError(f"{where}: row_step {row_step} is shorter than width × point_step")
    needed = (height - 1) * row_step + width * step
    if data.size < needed:
        raise SlamError(f"{where}: cloud data has {data.size} bytes, its layout needs {needed}")
    if data.size > height * row_step:  # points the header does not describe would be dropped
        raise SlamError(
            f"{where}: cloud data has {data.size} bytes, more than its layout's {height * row_step} "
            f"(height {height} × row_step {row_step}; width {width}, point_step {step})"
        )
    if row_step == width * step:
        return data[: height * row_step].reshape(height * width, step)
    grid = np.lib.stride_tricks.as_strided(
        data, shape=(height, width, step), strides=(row_step, step, 1), writeable=False
    )
    return np.ascontiguousarray(grid).reshape(height * width, step)


def cloud_array(msg: Any, where: str) -> np.ndarray:
    """All points of a cloud as a flat structured array with the message's field layout."""
    dtype = cloud_dtype(cloud_fields(msg), int(msg.point_step), where)
    raw = point_bytes(msg, where)
    if raw.shape[0] == 0:
        return np.zeros(0, dtype=dtype)
    return raw.view(dtype).reshape(-1)


def pointfields_for(dtype: np.dtype) -> list[CloudField]:
    """PointFields describing a (possibly padded) structured dtype."""
    fields = []
    for name in dtype.names or ():
        sub, offset = dtype.fields[name][:2]
        base = sub.base if sub.shape else sub
        code = base.str.lstrip("<>|=")
        if code not in DATATYPE_OF_CODE:
            raise SlamError(f"field '{name}': numpy type {base} has no PointField datatype")
        count = int(np.prod(sub.shape)) if sub.shape else 1
        fields.append(CloudField(name, int(offset), DATATYPE_OF_CODE[code], count))
    return fields


def make_pointcloud2(typestore: Any, header: Any, points: np.ndarray, is_dense: bool = True) -> Any:
    """An unorganized PointCloud2 message (height 1) holding a structured array's records."""
    points = np.ascontiguousarray(points)
    point_field = typestore.types["sensor_msgs/msg/PointField"]
    fields = [
        point_field(name=f.name, offset=f.offset, datatype=f.datatype, count=f.count)
        for f in pointfields_for(points.dtype)
    ]
    step = points.dtype.itemsize
    return typestore.types["sensor_msgs/msg/PointCloud2"](
        header=header,
        height=1,
        width=int(points.shape[0]),
        fields=fields,
        is_bigendian=False,
        point_step=step,
        row_step=step * int(points.shape[0]),
        data=points.view(np.uint8).reshape(-1),
        is_dense=is_dense,
    )


def subset_cloud(typestore: Any, msg: Any, indices: np.ndarray, where: str) -> Any:
    """A new cloud with the same header and fields holding the points at `indices` (flat index).

    Each surviving point keeps its bytes exactly, padding included.
    """
    raw = point_bytes(msg, where)[np.asarray(indices, dtype=np.int64)]
    kept = raw.view(cloud_dtype(cloud_fields(msg), int(msg.point_step), where)).reshape(-1)
    dense = all(
        bool(np.isfinite(kept[axis]).all()) for axis in ("x", "y", "z") if axis in kept.dtype.names
    )
    return typestore.types["sensor_msgs/msg/PointCloud2"](
        header=msg.header,
        height=1,
        width=int(raw.shape[0]),
        fields=list(msg.fields),
        is_bigendian=False,
        point_step=int(msg.point_step),
        row_step=int(msg.point_step) * int(raw.shape[0]),
        data=np.ascontiguousarray(raw).reshape(-1),
        is_dense=dense,
    )
