"""Copy a bag with one point-cloud topic's messages replaced, everything else byte-identical.

This is what pre-filters use: their output bags must be interchangeable with the input in any ROS
tool. Connections, message bytes, bag timestamps and order are kept; a replaced cloud always carries
the original header.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from slam.errors import SlamError
from slam.io.atomic import atomic_path
from slam.io.bag_source import POINTCLOUD2, BagSource
from slam.io.bag_writer import open_rosbags_writer

# Given the deserialized PointCloud2, return a replacement PointCloud2, or None to keep it as is.
CloudCallback = Callable[[Any], Any | None]


@dataclass
class RewriteStats:
    messages: int = 0
    replaced: int = 0


def _add_connection(writer: Any, conn: Any, fmt: str, typestore: Any) -> Any:
    msgdef = conn.msgdef.data if conn.msgdef else ""
    if fmt == "ros1":
        return writer.add_connection(
            conn.topic,
            conn.msgtype,
            msgdef=msgdef,
            md5sum=conn.digest,
            callerid=conn.ext.callerid,
            latching=conn.ext.latching,
        )
    known = bool(msgdef) and bool(conn.digest)
    return writer.add_connection(
        conn.topic,
        conn.msgtype,
        typestore=None if known else typestore,
        msgdef=msgdef if known else None,
        rihs01=conn.digest if known else None,
        serialization_format=conn.ext.serialization_format,
        offered_qos_profiles=conn.ext.offered_qos_profiles,
    )


def _connection_key(conn: Any) -> tuple:
    return (conn.topic, conn.msgtype, conn.digest, repr(conn.ext))


def rewrite_bag(
    source: BagSource,
    out: Path,
    topic: str,
    replace: CloudCallback,
    progress: Callable[[], None] | None = None,
    observe: dict[str, Callable[[Any], None]] | None = None,
) -> RewriteStats:
    """Write `out` in the source's format; only messages on `topic` may be replaced.

    `observe` maps other topics to callbacks that see their deserialized messages, in bag order,
    before the clouds that follow them (e.g. the IMU, to level a filter).
    """
    observe = observe or {}
    conns = source.connections(topic)
    if conns[0].msgtype != POINTCLOUD2:
        raise SlamError(f"{source.path}: topic '{topic}' is {conns[0].msgtype}, not {POINTCLOUD2}")
    typestore = source.typestore
    ros1 = source.format == "ros1"
    stats = RewriteStats()
    with atomic_path(Path(out)) as tmp:
        writer = open_rosbags_writer(tmp, source.format)
        writer.open()
        try:
            mapped: dict[tuple, Any] = {}
            for conn, timestamp, rawdata in source.raw_messages(list(source.reader.connections)):
                key = _connection_key(conn)
                if key not in mapped:
                    mapped[key] = _add_connection(writer, conn, source.format, typestore)
                data = rawdata
                if conn.topic in observe:
                    observe[conn.topic](source.deserialize(conn, timestamp, rawdata))
                if conn.topic == topic:
                    msg = source.deserialize(conn, timestamp, rawdata)
                    new = replace(msg)
                    if new is not None:
                        new.header = msg.header
                        serialize = typestore.serialize_ros1 if ros1 else typestore.serialize_cdr
                        data = serialize(new, conn.msgtype)
                        stats.replaced += 1
                writer.write(mapped[key], timestamp, data)
                stats.messages += 1
                if progress is not None:
                    progress()
        finally:
            writer.close()
    return stats
