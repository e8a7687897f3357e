"""Where in a ROS1 bag a corrupt record lies: the chunk (its number and byte offset in its file),
so that the error points at the damage, and a user can cut the bag there or re-record.

Reads rosbags' ROS1 reader structures (chunk infos, chunk records, message indexes); other bag
formats are not described (None).
"""

from __future__ import annotations

from io import BytesIO

from rosbags.highlevel import AnyReader
from rosbags.interfaces import Connection
from rosbags.rosbag1 import Reader as Ros1Reader
from rosbags.rosbag1.reader import Header, read_bytes, read_uint32


def _where(reader: Ros1Reader, index: int) -> str:
    info = reader.chunk_infos[index]
    return f"chunk {index + 1} of {len(reader.chunk_infos)} (byte {info.pos}) of {reader.path}"


def _chunk_is_sound(reader: Ros1Reader, index: int) -> bool:
    """Whether a chunk decompresses and its records (header, then data) fill it exactly."""
    chunk, bio = reader.chunks[reader.chunk_infos[index].pos], reader.bio
    assert bio is not None, "the bag is open"
    try:
        bio.seek(chunk.datapos)
        data = chunk.decompressor(read_bytes(bio, chunk.datasize))
        records = BytesIO(data)
        while records.tell() < len(data):
            Header.read(records)
            read_bytes(records, read_uint32(records))
    except Exception:  # lz4, bz2 and the record parser each raise their own types
        return False
    return True


def corrupt_chunk(reader: AnyReader, after: int | None) -> str | None:
    """The first unsound chunk among those holding messages from `after` (ns; None: from the
    start) on: where a read that failed after that time broke off."""
    for sub in reader.readers:
        if not isinstance(sub, Ros1Reader):
            continue
        for index, info in enumerate(sub.chunk_infos):
            if (after is None or info.end_time >= after) and not _chunk_is_sound(sub, index):
                return _where(sub, index)
    return None


def chunk_of(connection: Connection, timestamp: int) -> str | None:
    """The chunk holding a connection's message recorded at `timestamp` (ns)."""
    reader = connection.owner
    if not isinstance(reader, Ros1Reader):
        return None
    entry = next((e for e in reader.indexes.get(connection.id, []) if e.time == timestamp), None)
    if entry is None:
        return None
    index = next(i for i, info in enumerate(reader.chunk_infos) if info.pos == entry.chunk_pos)
    return _where(reader, index)
