"""What `slam info` reports: topics, counts, rates, and for point clouds their layout."""

from __future__ import annotations

from typing import Any

import numpy as np

from slam.io.bag_source import LASERSCAN, POINTCLOUD2, BagSource
from slam.io.compaction import compact_valid
from slam.io.kitti import KittiSource
from slam.io.pointcloud2 import DATATYPES, cloud_array, cloud_fields
from slam.io.source import Source
from slam.io.stamps import stamp_to_sec
from slam.io.time_fields import TimeField, detect_time_field, time_unit


def _summary(values: list[int]) -> dict[str, float]:
    if not values:
        return {"min": 0, "median": 0, "max": 0}
    return {"min": int(min(values)), "median": float(np.median(values)), "max": int(max(values))}


def _sample_bag_clouds(source: BagSource, topic: str, samples: int) -> dict[str, Any]:
    """Fields, time field and points per scan over up to `samples` clouds spread over the bag."""
    conns = source.connections(topic)
    reader = source.reader
    start, end = reader.start_time, reader.end_time
    total = sum(c.msgcount for c in conns)
    starts = (
        [None]
        if total <= samples
        else [start + (end - start) * k // samples for k in range(samples)]
    )
    seen: set[int] = set()
    points: list[int] = []
    valid: list[int] = []
    first_msg = None
    for t0 in starts:
        for conn, timestamp, rawdata in source.raw_messages(conns, start=t0):
            if timestamp in seen:
                continue
            seen.add(timestamp)
            msg = source.deserialize(conn, timestamp, rawdata)
            first_msg = first_msg or msg
            scan = source.decode_message(conn, msg)
            points.append(
                int(msg.width) * int(msg.height) if conn.msgtype == POINTCLOUD2 else len(msg.ranges)
            )
            valid.append(len(scan))
            if t0 is not None:
                break
    info: dict[str, Any] = {
        "sampled": len(points),
        "points": _summary(points),
        "valid_points": _summary(valid),
    }
    if first_msg is not None and conns[0].msgtype == POINTCLOUD2:
        fields = cloud_fields(first_msg)
        info["fields"] = [
            {
                "name": f.name,
                "type": DATATYPES.get(f.datatype, f"?{f.datatype}"),
                "offset": f.offset,
                "count": f.count,
            }
            for f in fields
        ]
        info["point_step"] = int(first_msg.point_step)
        info["organized"] = int(first_msg.height) > 1
        spec = detect_time_field(fields, source.config.time_field)
        info["time_field"] = (
            None if spec is None else _time_field_info(source, topic, first_msg, spec)
        )
        info["frame_id"] = str(first_msg.header.frame_id)
    return info


def _time_field_info(source: BagSource, topic: str, msg: Any, spec: TimeField) -> dict[str, Any]:
    """The time field and the unit its values fit (those of the cloud's valid points)."""
    where = f"{source.path}: topic '{topic}'"
    arr = cloud_array(msg, where)
    *_, values = compact_valid(arr["x"], arr["y"], arr["z"], None, None, arr[spec.name])
    stamp = stamp_to_sec(msg.header.stamp)
    unit = time_unit(values, spec, stamp, source.config.advanced.sweep_period, where)
    return {"name": spec.name, "driver": spec.driver, "unit": unit.label, "absolute": unit.absolute}


def describe(source: Source, samples: int = 20) -> dict[str, Any]:
    """A JSON-ready description of a source."""
    duration = source.duration()
    topics = []
    for t in source.topics():
        entry: dict[str, Any] = {
            "topic": t.name,
            "type": t.msgtype,
            "count": t.count,
            "rate_hz": round((t.count - 1) / duration, 3) if duration > 0 and t.count > 1 else None,
        }
        if isinstance(source, BagSource) and t.msgtype in (POINTCLOUD2, LASERSCAN):
            entry["cloud"] = _sample_bag_clouds(source, t.name, samples)
        topics.append(entry)
    if isinstance(source, KittiSource):
        picks = np.unique(np.linspace(0, len(source.files) - 1, samples).astype(int))
        sizes = [len(source.scan(int(i))) for i in picks]
        topics[0]["cloud"] = {
            "sampled": len(sizes),
            "points": _summary(sizes),
            "valid_points": _summary(sizes),
            "fields": [
                {"name": n, "type": "f4", "offset": 4 * i, "count": 1} for i, n in enumerate("xyz")
            ]
            + [{"name": "reflectance", "type": "f4", "offset": 12, "count": 1}],
            "time_field": {
                "name": "azimuth",
                "driver": "KITTI (derived)",
                "unit": "s",
                "absolute": False,
            }
            if source.config.advanced.kitti_azimuth_time
            else None,
        }
    return {
        "path": str(source.path),
        "format": source.format,
        "duration_s": round(duration, 6),
        "topics": topics,
    }
