"""Robust reading of MCAP logs, shared by report, plot, replay, recover and the viewer.

The reader walks the file record by record from the start (it never needs the summary or
the index), so it reads complete files, files whose writer was killed (no summary, a torn
last chunk) and files with a damaged chunk in the middle alike. Whatever can be read is
yielded; everything that could not be read is described in ``LogReader.problems`` instead
of being dropped silently. A file that is not MCAP at all (or is empty) raises a
:class:`McapLogError` whose message says what the file is and what to do.

Typical use::

    reader = LogReader("runs/swap4.mcap")
    for topic, schema_name, log_time, publish_time, data in reader.messages():
        ...
    for problem in reader.problems:
        print("warning:", problem, file=sys.stderr)
"""

from __future__ import annotations

import io
import os
import struct
import zlib
from collections.abc import Collection, Iterator
from dataclasses import dataclass, field
from typing import BinaryIO, NamedTuple

from mcap.data_stream import ReadDataStream
from mcap.exceptions import McapError
from mcap.opcode import Opcode
from mcap.records import (
    Attachment,
    Channel,
    Chunk,
    DataEnd,
    Footer,
    Header,
    McapRecord,
    Message,
    Metadata,
    Schema,
)

MCAP_MAGIC = b"\x89MCAP0\r\n"
_RECORD_PREFIX = struct.Struct("<BQ")

#: records bigger than this are treated as corruption (a torn length field), in bytes
MAX_RECORD_BYTES = 1 << 31


class McapLogError(Exception):
    """A file cannot be read as an MCAP log at all; the message says why and what to do."""


class EmptyLogError(McapLogError):
    """The file exists but holds no bytes (or not even the MCAP magic)."""


class NotMcapError(McapLogError):
    """The file does not start with the MCAP magic bytes."""


class LogMessage(NamedTuple):
    """One recorded message.

    ``log_time`` is the receive time and ``publish_time`` the message's header stamp, both
    in integer nanoseconds; ``data`` is the payload exactly as it was recorded (for zencbf
    logs: CDR bytes as they crossed the wire).
    """

    topic: str
    schema_name: str
    log_time: int
    publish_time: int
    data: bytes


@dataclass
class ChannelInfo:
    """A channel of the log together with its schema (``schema_name`` is "" without one)."""

    id: int
    topic: str
    message_encoding: str
    schema_name: str
    schema_encoding: str
    metadata: dict[str, str] = field(default_factory=dict)


def _check_file(path: str | os.PathLike[str]) -> int:
    """Return the size of ``path`` in bytes, or raise a McapLogError saying what is wrong."""
    name = os.fspath(path)
    if not os.path.exists(name):
        raise McapLogError(f"{name}: no such file; pass the path of an .mcap log")
    if os.path.isdir(name):
        raise McapLogError(f"{name} is a directory; pass the path of an .mcap log inside it")
    size = os.path.getsize(name)
    if size == 0:
        raise EmptyLogError(
            f"{name} is empty (0 bytes): the recorder wrote nothing, probably because it was "
            "killed before its first flush; there is nothing to recover"
        )
    with open(name, "rb") as f:
        head = f.read(len(MCAP_MAGIC))
    if len(head) < len(MCAP_MAGIC):
        if MCAP_MAGIC.startswith(head):
            raise EmptyLogError(
                f"{name} holds only {size} byte(s) of the MCAP magic and no records; "
                "there is nothing to read or recover"
            )
        raise NotMcapError(f"{name} is not an MCAP file ({size} bytes, starts with {head!r})")
    if head != MCAP_MAGIC:
        hint = ""
        if head.startswith(b"SQLite"):
            hint = "; it looks like a ROS 2 .db3 bag: convert it with `ros2 bag convert`"
        elif head.startswith(b"#ROSBAG"):
            hint = "; it looks like a ROS 1 bag"
        raise NotMcapError(
            f"{name} is not an MCAP file: it starts with {head!r} instead of the MCAP magic "
            f"{MCAP_MAGIC!r}{hint}"
        )
    return size


def _parse_record(opcode: int, body: bytes) -> McapRecord | None:
    """Parse one record body; None for opcodes this reader does not need (indexes etc.)."""
    stream = ReadDataStream(io.BytesIO(body))
    if opcode == Opcode.MESSAGE:
        return Message.read(stream, len(body))
    if opcode == Opcode.CHUNK:
        return Chunk.read(stream)
    if opcode == Opcode.SCHEMA:
        return Schema.read(stream)
    if opcode == Opcode.CHANNEL:
        return Channel.read(stream)
    if opcode == Opcode.METADATA:
        return Metadata.read(stream)
    if opcode == Opcode.ATTACHMENT:
        return Attachment.read(stream)
    if opcode == Opcode.HEADER:
        return Header.read(stream)
    if opcode == Opcode.DATA_END:
        return DataEnd.read(stream)
    if opcode == Opcode.FOOTER:
        return Footer.read(stream)
    return None


def _decompress(chunk: Chunk) -> bytes:
    if chunk.compression == "zstd":
        import zstandard

        return zstandard.decompress(chunk.data, chunk.uncompressed_size)
    if chunk.compression == "lz4":
        import lz4.frame

        return lz4.frame.decompress(chunk.data)
    if chunk.compression == "":
        return chunk.data
    raise McapError(f"unsupported chunk compression {chunk.compression!r}")


class LogReader:
    """Sequential, fault-tolerant reader of one MCAP file.

    Construction checks that the file exists, is not empty and starts with the MCAP magic
    (raising :class:`McapLogError` otherwise). Each call of :meth:`records` or
    :meth:`messages` reads the file again from the start; while doing so it fills
    :attr:`header`, :attr:`schemas`, :attr:`channels`, :attr:`metadata`, sets
    :attr:`complete` (a footer was reached) and appends to :attr:`problems` one sentence per
    part that could not be read.
    """

    def __init__(self, path: str | os.PathLike[str]) -> None:
        self.path = os.fspath(path)
        self.size = _check_file(self.path)
        self.header: Header | None = None
        self.schemas: dict[int, Schema] = {}
        self.channels: dict[int, ChannelInfo] = {}
        self.metadata: dict[str, dict[str, str]] = {}
        self.problems: list[str] = []
        self.complete = False

    # -- low level -------------------------------------------------------------------------

    def _top_level(self, f: BinaryIO) -> Iterator[tuple[int, int, bytes]]:
        """Yield (offset, opcode, body) of each complete top-level record, stop at damage."""
        f.seek(len(MCAP_MAGIC))
        offset = len(MCAP_MAGIC)
        while True:
            prefix = f.read(_RECORD_PREFIX.size)
            if not prefix:
                self.problems.append(
                    f"the file ends at byte {offset} without a footer (the writer did not "
                    "finish: killed or crashed); everything before was read"
                )
                return
            if len(prefix) < _RECORD_PREFIX.size:
                self._truncated(offset)
                return
            opcode, length = _RECORD_PREFIX.unpack(prefix)
            if length > MAX_RECORD_BYTES or offset + _RECORD_PREFIX.size + length > self.size:
                self._truncated(offset)
                return
            body = f.read(length)
            if len(body) < length:
                self._truncated(offset)
                return
            yield offset, opcode, body
            offset += _RECORD_PREFIX.size + length
            if opcode == Opcode.FOOTER:
                return

    def _truncated(self, offset: int) -> None:
        self.problems.append(
            f"the file is truncated: the record at byte {offset} is incomplete "
            f"({self.size - offset} trailing bytes unreadable, writer killed mid-write?); "
            "everything before was read"
        )

    def _chunk_records(self, offset: int, chunk: Chunk) -> Iterator[McapRecord]:
        try:
            data = _decompress(chunk)
        except Exception as exc:  # any codec error means this chunk is lost, not the file
            self.problems.append(f"chunk at byte {offset} cannot be decompressed ({exc}); skipped")
            return
        if chunk.uncompressed_crc and zlib.crc32(data) != chunk.uncompressed_crc:
            self.problems.append(f"chunk at byte {offset} fails its CRC check; skipped")
            return
        pos = 0
        while pos < len(data):
            if pos + _RECORD_PREFIX.size > len(data):
                self.problems.append(f"chunk at byte {offset} ends inside a record; rest skipped")
                return
            opcode, length = _RECORD_PREFIX.unpack_from(data, pos)
            start = pos + _RECORD_PREFIX.size
            if start + length > len(data):
                self.problems.append(f"chunk at byte {offset} ends inside a record; rest skipped")
                return
            try:
                record = _parse_record(opcode, data[start : start + length])
            except Exception as exc:
                self.problems.append(f"unreadable record in chunk at byte {offset} ({exc})")
                record = None
            if record is not None:
                yield record
            pos = start + length

    def records(self) -> Iterator[McapRecord]:
        """Every readable data record in file order, chunks opened.

        Yields Header, Schema, Channel, Message, Metadata and Attachment records (indexes,
        statistics and the summary are skipped; schemas and channels repeated in the
        summary are yielded only the first time they are seen).
        """
        self.problems = []
        self.complete = False
        seen_schema: set[int] = set()
        seen_channel: set[int] = set()
        with open(self.path, "rb") as f:
            for offset, opcode, body in self._top_level(f):
                try:
                    record = _parse_record(opcode, body)
                except Exception as exc:
                    self.problems.append(f"unreadable record (opcode {opcode}) at byte {offset}")
                    self.problems[-1] += f" ({exc}); skipped"
                    continue
                if record is None:
                    continue
                if isinstance(record, Footer):
                    self.complete = True
                    return
                inner = (
                    self._chunk_records(offset, record) if isinstance(record, Chunk) else (record,)
                )
                for rec in inner:
                    if isinstance(rec, Schema):
                        if rec.id in seen_schema:
                            continue
                        seen_schema.add(rec.id)
                        self.schemas[rec.id] = rec
                    elif isinstance(rec, Channel):
                        if rec.id in seen_channel:
                            continue
                        seen_channel.add(rec.id)
                        self._add_channel(rec)
                    elif isinstance(rec, Header):
                        self.header = rec
                    elif isinstance(rec, Metadata):
                        self.metadata[rec.name] = dict(rec.metadata)
                    elif isinstance(rec, DataEnd):
                        continue
                    yield rec

    def _add_channel(self, channel: Channel) -> None:
        schema = self.schemas.get(channel.schema_id)
        if channel.schema_id and schema is None:
            self.problems.append(
                f"channel {channel.topic!r} refers to schema {channel.schema_id}, which is "
                "not in the readable part of the file"
            )
        self.channels[channel.id] = ChannelInfo(
            id=channel.id,
            topic=channel.topic,
            message_encoding=channel.message_encoding,
            schema_name=schema.name if schema else "",
            schema_encoding=schema.encoding if schema else "",
            metadata=dict(channel.metadata),
        )

    def raw_messages(
        self, *, topics: Collection[str] | None = None
    ) -> Iterator[tuple[ChannelInfo, Message]]:
        """(channel, Message record) for every readable message in file order."""
        unknown: set[int] = set()
        for rec in self.records():
            if not isinstance(rec, Message):
                continue
            channel = self.channels.get(rec.channel_id)
            if channel is None:
                if rec.channel_id not in unknown:
                    unknown.add(rec.channel_id)
                    self.problems.append(
                        f"messages on channel id {rec.channel_id} skipped: its channel record "
                        "is not in the readable part of the file"
                    )
                continue
            if topics is not None and channel.topic not in topics:
                continue
            yield channel, rec

    def messages(self, *, topics: Collection[str] | None = None) -> Iterator[LogMessage]:
        """Every readable message as a :class:`LogMessage`, in file order.

        File order is receive order for logs written by ``tools.log.recorder``. ``topics``
        restricts the output to those channel topics (Zenoh keys).
        """
        for channel, msg in self.raw_messages(topics=topics):
            yield LogMessage(
                channel.topic, channel.schema_name, msg.log_time, msg.publish_time, msg.data
            )

    def read_all_metadata(self) -> dict[str, dict[str, str]]:
        """Read the whole file once and return its metadata records by name."""
        for _ in self.records():
            pass
        return dict(self.metadata)


def iter_messages(
    path: str | os.PathLike[str], *, topics: Collection[str] | None = None
) -> Iterator[LogMessage]:
    """Shorthand for ``LogReader(path).messages(topics=topics)`` (problems are not reported)."""
    return LogReader(path).messages(topics=topics)


def read_metadata(path: str | os.PathLike[str]) -> dict[str, dict[str, str]]:
    """All metadata records of the log at ``path``: record name -> key/value strings."""
    return LogReader(path).read_all_metadata()
