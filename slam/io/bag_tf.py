"""The mounting a bag states itself: its /tf_static (and first /tf) transforms and the frame each
sensor's messages are in, read in a cheap pass that touches no more than a few messages."""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from slam.config.input import InputConfig
from slam.io.bag_source import BagSource
from slam.io.source import RecordKind
from slam.io.tf_tree import FrameTransform, TfTree

TF_TOPICS = ("/tf", "/tf_static")  # in this order: /tf_static's transform of a frame wins
TF_MSGTYPE = "tf2_msgs/msg/TFMessage"
TF_DYNAMIC_MESSAGES = 100  # /tf messages read: a driver that puts its mounting there sends it early


@dataclass
class BagMounting:
    """The transform tree of a bag and the frame_id of the first scan, IMU and GNSS message."""

    tree: TfTree
    frames: dict[RecordKind, str] = field(default_factory=dict)


def read_bag_mounting(paths: list[Path], config: InputConfig) -> BagMounting:
    with BagSource(paths, config) as source:
        frames: dict[RecordKind, str] = {}
        for kind in ("scan", "imu", "gnss"):
            topic = source.resolve_topic(kind, required=False)
            first = next(source.messages(topic), None) if topic else None
            if first is not None:
                frames[kind] = str(first.header.frame_id)
        return BagMounting(TfTree(_transforms(source)), frames)


def _transforms(source: BagSource) -> list[FrameTransform]:
    """The transforms of the first messages on /tf, then every transform on /tf_static."""
    found: list[FrameTransform] = []
    for topic in TF_TOPICS:
        conns = [
            c for c in source.reader.connections if c.topic == topic and c.msgtype == TF_MSGTYPE
        ]
        if not conns:
            continue
        for n, (conn, timestamp, raw) in enumerate(source.raw_messages(conns)):
            if topic == "/tf" and n >= TF_DYNAMIC_MESSAGES:
                break
            msg = source.deserialize(conn, timestamp, raw)
            found += [_frame_transform(t, topic) for t in msg.transforms]
    return found


def _frame_transform(stamped: Any, topic: str) -> FrameTransform:
    r, t = stamped.transform.rotation, stamped.transform.translation
    return FrameTransform(
        str(stamped.header.frame_id),
        str(stamped.child_frame_id),
        (float(r.x), float(r.y), float(r.z), float(r.w)),
        (float(t.x), float(t.y), float(t.z)),
        topic,
    )
