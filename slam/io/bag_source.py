"""Streaming reader for ROS1 bags (split bags too), ROS2 sqlite3 bag folders and MCAP files."""

from __future__ import annotations

from collections import deque
from collections.abc import Iterable, Iterator
from concurrent.futures import Future, ThreadPoolExecutor
from pathlib import Path
from typing import Any

import numpy as np
from rosbags.highlevel import AnyReader
from rosbags.interfaces import Connection
from rosbags.typesys import Stores, get_typestore

from slam.config.input import InputConfig
from slam.errors import SlamError
from slam.io.records import GnssFix, ImuSample, Record, Scan
from slam.io.ros1_chunks import chunk_of, corrupt_chunk
from slam.io.scan_decoding import decode_laserscan, decode_pointcloud2
from slam.io.source import ALL_KINDS, RecordKind, StreamStats, TopicInfo, reorder_by_stamp
from slam.io.stamps import stamp_to_sec
from slam.io.time_fields import TimeFieldError

POINTCLOUD2 = "sensor_msgs/msg/PointCloud2"
LASERSCAN = "sensor_msgs/msg/LaserScan"
IMU = "sensor_msgs/msg/Imu"
NAVSATFIX = "sensor_msgs/msg/NavSatFix"

KIND_TYPES: dict[RecordKind, tuple[str, ...]] = {
    "scan": (POINTCLOUD2, LASERSCAN),
    "imu": (IMU,),
    "gnss": (NAVSATFIX,),
}
DECODE_AHEAD = 2  # messages decoded ahead of the consumer

KIND_FLAGS: dict[RecordKind, str] = {
    "scan": "--scan-topic",
    "imu": "--imu-topic",
    "gnss": "--gnss-topic",
}


def _cov3(values: Any) -> np.ndarray:
    return np.asarray(values, dtype=np.float64).reshape(3, 3)


def _vec3(v: Any) -> np.ndarray:
    return np.array([v.x, v.y, v.z], dtype=np.float64)


def decode_imu(msg: Any) -> ImuSample:
    """`sensor_msgs/Imu`; orientation is None where its covariance flags it unknown (-1)."""
    orientation_cov = _cov3(msg.orientation_covariance)
    q = msg.orientation
    quat = np.array([q.x, q.y, q.z, q.w], dtype=np.float64)
    known = orientation_cov[0, 0] != -1 and np.isfinite(quat).all() and np.linalg.norm(quat) > 0.5
    return ImuSample(
        stamp=stamp_to_sec(msg.header.stamp),
        angular_velocity=_vec3(msg.angular_velocity),
        linear_acceleration=_vec3(msg.linear_acceleration),
        orientation=quat if known else None,
        orientation_covariance=orientation_cov,
        angular_velocity_covariance=_cov3(msg.angular_velocity_covariance),
        linear_acceleration_covariance=_cov3(msg.linear_acceleration_covariance),
        frame_id=str(msg.header.frame_id),
    )


def decode_navsatfix(msg: Any) -> GnssFix:
    """`sensor_msgs/NavSatFix`, kept whatever its status or values."""
    return GnssFix(
        stamp=stamp_to_sec(msg.header.stamp),
        latitude=float(msg.latitude),
        longitude=float(msg.longitude),
        altitude=float(msg.altitude),
        status=int(msg.status.status),
        service=int(msg.status.service),
        covariance=_cov3(msg.position_covariance),
        covariance_type=int(msg.position_covariance_type),
        frame_id=str(msg.header.frame_id),
    )


def bag_paths(paths: list[Path]) -> list[Path]:
    """Normalise what a user may name: split ROS1 bags, a ROS2 folder, its .db3, an .mcap file."""
    for p in paths:
        if not p.exists():
            raise SlamError(f"{p}: no such file or directory")
    if (
        len(paths) == 1
        and paths[0].suffix == ".db3"
        and (paths[0].parent / "metadata.yaml").exists()
    ):
        return [paths[0].parent]
    if len(paths) == 1 and paths[0].is_dir() and not (paths[0] / "metadata.yaml").exists():
        mcaps = sorted(paths[0].glob("*.mcap"))
        if len(mcaps) == 1:  # an MCAP recording in a folder without ROS2 metadata
            return mcaps
        if len(mcaps) > 1:
            raise SlamError(f"{paths[0]}: {len(mcaps)} .mcap files and no metadata.yaml; name one")
    if len(paths) > 1 and any(p.is_dir() or p.suffix != ".bag" for p in paths):
        raise SlamError(f"{paths[1]}: only ROS1 .bag files can be combined (split bags)")
    return paths


def restamp(record: Record, seconds: float, sweep_period: float) -> None:
    """Stamp a record with its bag record time; a sweep is taken to end then, as a driver writes
    it once complete (its per-point offsets kept)."""
    if isinstance(record, Scan):
        timed = record.time is not None and record.time.size > 0
        record.sweep_start = seconds - (float(record.time.max()) if timed else sweep_period)
    record.stamp = seconds


class BagSource:
    """Records from a bag, streamed message by message in stamp order (`input.stamp_source`)."""

    def __init__(self, paths: list[Path], config: InputConfig | None = None) -> None:
        self.paths = bag_paths([Path(p) for p in paths])
        self.path = self.paths[0]
        self.config = config or InputConfig()
        self.stats = StreamStats()
        self.format = "unknown"
        self._reader: AnyReader | None = None

    # -- opening ---------------------------------------------------------------------------------
    def __enter__(self) -> BagSource:
        try:
            reader = AnyReader(self.paths, default_typestore=get_typestore(Stores.ROS2_HUMBLE))
            reader.open()
        except Exception as exc:  # rosbags raises several types for unreadable input
            hint = (
                "; an unindexed ROS1 bag needs `rosbag reindex`"
                if "index" in str(exc).lower()
                else ""
            )
            raise SlamError(f"{self.path}: not a readable ROS bag ({_reason(exc)}{hint})") from exc
        self._reader = reader
        self.format = _format_of(reader)
        return self

    def __exit__(self, *exc: object) -> None:
        if self._reader is not None:
            self._reader.close()
            self._reader = None

    @property
    def reader(self) -> AnyReader:
        if self._reader is None:
            raise RuntimeError("BagSource used outside its `with` block")
        return self._reader

    @property
    def typestore(self) -> Any:
        return self.reader.typestore

    # -- what is in it ---------------------------------------------------------------------------
    def topics(self) -> list[TopicInfo]:
        counts: dict[tuple[str, str], int] = {}
        for c in self.reader.connections:
            counts[(c.topic, c.msgtype)] = counts.get((c.topic, c.msgtype), 0) + c.msgcount
        return [TopicInfo(t, m, n) for (t, m), n in sorted(counts.items())]

    def duration(self) -> float:
        """Seconds from the first to the last message (0 for fewer than two)."""
        if self.reader.message_count < 2:
            return 0.0
        return (self.reader.end_time - self.reader.start_time) * 1e-9

    def connections(self, topic: str) -> list[Connection]:
        found = [c for c in self.reader.connections if c.topic == topic]
        if not found:
            names = ", ".join(sorted({c.topic for c in self.reader.connections})) or "none"
            raise SlamError(f"{self.path}: topic '{topic}' does not exist (topics: {names})")
        return found

    def resolve_topic(self, kind: RecordKind, required: bool = True) -> str | None:
        """The configured topic of a kind, else the single topic of its message type."""
        return self.find_topic(
            KIND_TYPES[kind], getattr(self.config, f"{kind}_topic"), KIND_FLAGS[kind], required
        )

    def find_topic(
        self, types: tuple[str, ...], configured: str | None, flag: str, required: bool = True
    ) -> str | None:
        """`configured`, checked to be of one of `types`, else the single topic of those types
        (several: an error naming `flag`, the option that chooses)."""
        if configured:
            conns = self.connections(configured)
            if conns[0].msgtype not in types:
                raise SlamError(
                    f"{self.path}: topic '{configured}' is {conns[0].msgtype}, not {' or '.join(types)}"
                )
            return configured
        for msgtype in types:
            candidates = sorted({c.topic for c in self.reader.connections if c.msgtype == msgtype})
            if len(candidates) == 1:
                return candidates[0]
            if len(candidates) > 1:
                raise SlamError(
                    f"{self.path}: several {msgtype} topics ({', '.join(candidates)}); "
                    f"choose one with {flag}"
                )
        if required:
            raise SlamError(f"{self.path}: no {' or '.join(types)} topic in the bag")
        return None

    def messages(self, topic: str) -> Iterator[Any]:
        """A topic's deserialized messages in bag order."""
        for connection, timestamp, rawdata in self.raw_messages(self.connections(topic)):
            yield self.deserialize(connection, timestamp, rawdata)

    def deserialize(self, connection: Connection, timestamp: int, rawdata: bytes) -> Any:
        """A raw message to its object; one that does not deserialize is named by its topic and
        record time, and in a ROS1 bag by its chunk."""
        try:
            return self.reader.deserialize(rawdata, connection.msgtype)
        except Exception as exc:  # rosbags' deserializers raise several types for bad bytes
            chunk = chunk_of(connection, timestamp)
            raise SlamError(
                f"{self.path}: topic '{connection.topic}': the message recorded at "
                f"{timestamp * 1e-9:.3f} s is corrupt ({_reason(exc)})"
                + (f", in {chunk}" if chunk else "")
            ) from exc

    # -- streaming -------------------------------------------------------------------------------
    def decode_message(
        self, connection: Connection, msg: Any, record_time: float | None = None
    ) -> Record:
        """A deserialized message to its record, with errors naming the bag and topic; stamped
        with `record_time` (s) where `input.stamp_source` is "record"."""
        where = f"{self.path}: topic '{connection.topic}'"
        if connection.msgtype == POINTCLOUD2:
            record: Record = decode_pointcloud2(msg, self.config, where)
        elif connection.msgtype == LASERSCAN:
            record = decode_laserscan(msg, where)
        elif connection.msgtype == IMU:
            record = decode_imu(msg)
        elif connection.msgtype == NAVSATFIX:
            record = decode_navsatfix(msg)
        else:
            raise SlamError(f"{where}: {connection.msgtype} is not a scan, IMU or GNSS type")
        record.topic = connection.topic
        if self.config.stamp_source == "record" and record_time is not None:
            restamp(record, record_time, self.config.advanced.sweep_period)
        return record

    def raw_messages(
        self, connections: list[Connection], start: int | None = None, stop: int | None = None
    ) -> Iterator[tuple[Connection, int, bytes]]:
        """Raw messages in bag order; a truncated or corrupt bag is reported, not a traceback."""
        iterator = self.reader.messages(connections=connections, start=start, stop=stop)
        last = start  # ns: the failing chunk holds messages from here on
        while True:
            try:
                item = next(iterator)
            except StopIteration:
                return
            except Exception as exc:
                chunk = corrupt_chunk(self.reader, last)
                raise SlamError(
                    f"{self.path}: bag is truncated or corrupt ({_reason(exc)})"
                    + (f"; the first bad chunk is {chunk}" if chunk else "")
                ) from exc
            last = item[1]
            yield item

    def records(self, kinds: Iterable[RecordKind] = ALL_KINDS) -> Iterator[Record]:
        """Scans, IMU samples and fixes in stamp order. Kinds the bag lacks are skipped,
        except scans, which must exist when asked for."""
        topics = [self.resolve_topic(k, required=(k == "scan")) for k in kinds]
        conns = [c for t in topics if t for c in self.connections(t)]

        # Clouds are decoded on a worker thread as soon as they are read (the compiled compaction
        # releases the GIL), so decoding overlaps with reading the next messages.
        with ThreadPoolExecutor(max_workers=1, thread_name_prefix="slam-decode") as pool:
            by_record_time = self.config.stamp_source == "record"

            def by_stamp() -> Iterator[tuple[str, float, Future]]:
                for connection, timestamp, rawdata in self.raw_messages(conns):
                    msg = self.deserialize(connection, timestamp, rawdata)
                    recorded = timestamp * 1e-9
                    decoded = pool.submit(self.decode_message, connection, msg, recorded)
                    stamp = recorded if by_record_time else stamp_to_sec(msg.header.stamp)
                    yield connection.topic, stamp, decoded

            streams = {c.topic for c in conns if c.msgcount > 0}
            reordered = reorder_by_stamp(
                by_stamp(),
                self.config.advanced.reorder_window,
                self.stats,
                streams,
                self.config.advanced.reorder_jitter,
            )
            # a little slack, so that decoding never waits on reading
            ahead: deque[Future] = deque()
            for decoded in reordered:
                ahead.append(decoded)
                if len(ahead) > DECODE_AHEAD:
                    yield from self._counted(ahead.popleft())
            while ahead:
                yield from self._counted(ahead.popleft())

    def _counted(self, decoded: Future) -> Iterator[Record]:
        """The decoded record, counted; a scan whose times fit no unit once scans have come is
        skipped and counted, not the end of the run."""
        try:
            record = decoded.result()
        except TimeFieldError:
            if not self.stats.yielded.get(Scan.__name__):
                raise
            self.stats.bad_time_scans += 1
            return
        self.stats.count(type(record).__name__)
        yield record


def _format_of(reader: AnyReader) -> str:
    if not reader.is2:
        return "ros1"
    storage = reader.readers[0].storage  # type: ignore[attr-defined]
    files = [
        str(f.get("path", "")) if isinstance(f, dict) else str(f)
        for f in getattr(storage, "files", [])
    ]
    files = files or [type(storage).__name__]  # a bare .mcap file is read by McapReader
    return "ros2-mcap" if any("mcap" in f.lower() for f in files) else "ros2-sqlite3"


def _reason(exc: BaseException) -> str:
    text = str(exc).strip().splitlines()
    return f"{type(exc).__name__}: {text[0]}" if text else type(exc).__name__
