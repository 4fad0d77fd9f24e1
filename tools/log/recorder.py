"""Crash-safe MCAP recording of Zenoh traffic (ROS 2 profile, payloads as received).

Two layers:

* :class:`LogWriter` turns (Zenoh key, payload bytes, receive time, sequence number) into
  MCAP messages: one channel per key, ``ros2msg`` schemas from :mod:`schemas.definitions`,
  ``cdr`` encoding, the payload stored byte for byte. ``log_time`` is the receive time,
  ``publish_time`` the header stamp read straight from the CDR bytes (nothing is decoded and
  re-encoded). Chunks are at most ``chunk_size`` bytes, zstd-compressed, and closed and
  flushed to the OS at least every ``flush_interval`` seconds, so a SIGKILLed recorder
  leaves a file a non-seeking reader reads, missing at most that long. Per key it counts
  messages and compares them with the publishers' sequence numbers (gaps are counted, not
  hidden). For each pose it also writes a ``tf2_msgs/msg/TFMessage`` (world -> robot) on
  the channel :data:`TF_TOPIC` so Foxglove's 3D panel shows poses and scans without setup.
* :class:`Recorder` subscribes a Zenoh session to ``<prefix>/**`` and feeds a LogWriter
  from a background thread (the subscriber callback only queues the sample)::

      with zenoh.open(conf) as session, Recorder(path, session=session, prefix="zencbf",
                                                  metadata={"scenario_toml": text}) as rec:
          ...
          print(format_stats(rec.stats()))
"""

from __future__ import annotations

import json
import os
import queue
import struct
import sys
import threading
import time
from collections.abc import Mapping
from dataclasses import asdict, dataclass
from typing import Any

from mcap.writer import CompressionType, Writer

from schemas import codec, messages, validate
from schemas.definitions import message_def, ros2msg_definition
from schemas.keys import message_type_for_topic, parse_key
from schemas.peek import peek_frame_id, peek_pose_raw, peek_scan, peek_twist
from schemas.wire import BridgeWire, Ros2Wire, Wire

#: channel of the derived world -> robot transforms; a leading "/" keeps it out of the
#: Zenoh key space, so replay never republishes it
TF_TOPIC = "/tf"
TF_TYPE = "tf2_msgs/msg/TFMessage"
POSE_TYPE = "geometry_msgs/msg/PoseStamped"
#: name of the metadata record holding the run's scenario file and parameters
METADATA_NAME = "zencbf"
#: name of the metadata record the recorder appends on close: per-topic accounting
STATS_METADATA_NAME = "zencbf.recording"
DEFAULT_CHUNK_SIZE = 64 * 1024
DEFAULT_FLUSH_INTERVAL = 0.25
_SEQ = struct.Struct("<Q")
_STAMP_LE = struct.Struct("<iI")
_STAMP_BE = struct.Struct(">iI")
_STAMP_LEADERS = {"std_msgs/msg/Header", "builtin_interfaces/msg/Time"}


# -- accounting ----------------------------------------------------------------------------


@dataclass
class TopicStats:
    """Accounting for one Zenoh key.

    ``received`` messages were written. ``missing`` counts messages the publisher's sequence
    numbers say were sent but never arrived, in ``gaps`` separate holes; ``late`` arrived
    out of order (they had been counted missing, and are not any more); ``restarts`` counts
    sequences that started again from 0 (a publisher restarted); ``without_seq`` messages
    carried no sequence attachment; ``absurd`` were well formed but make no sense
    (:mod:`schemas.validate`: NaN, far away, wrong frame, ...), recorded as they came but
    not used to derive transforms. Times are receive times in ns since the Unix epoch.
    ``seq_base``: the first sequence number of a publisher (0 on the bridge wire, 1 on ros2).
    """

    key: str
    type_name: str
    received: int = 0
    bytes: int = 0
    first_seq: int | None = None
    last_seq: int | None = None
    missing: int = 0
    gaps: int = 0
    late: int = 0
    restarts: int = 0
    without_seq: int = 0
    absurd: int = 0
    first_log_time: int = 0
    last_log_time: int = 0
    seq_base: int = 0

    def count(self, seq: int | None, size: int, log_time: int) -> None:
        """Account one received message with publisher sequence ``seq`` (None if absent)."""
        if self.received == 0:
            self.first_log_time = log_time
        self.received += 1
        self.bytes += size
        self.last_log_time = log_time
        if seq is None:
            self.without_seq += 1
            return
        last = self.last_seq
        if last is None:
            self.first_seq = self.last_seq = seq
        elif seq == last + 1:
            self.last_seq = seq
        elif seq > last + 1:
            self.gaps += 1
            self.missing += seq - last - 1
            self.last_seq = seq
        elif seq == self.seq_base:
            self.restarts += 1
            self.last_seq = seq
        else:
            self.late += 1
            self.missing = max(0, self.missing - 1)

    def to_dict(self) -> dict[str, Any]:
        return asdict(self)


def format_stats(stats: Mapping[str, TopicStats]) -> str:
    """A human-readable table of per-key counts and gaps (one line per key)."""
    lines = [f"{'key':<32} {'received':>9} {'missing':>8} {'gaps':>5} {'late':>5}  type"]
    for key in sorted(stats):
        s = stats[key]
        lines.append(
            f"{key:<32} {s.received:>9} {s.missing:>8} {s.gaps:>5} {s.late:>5}  {s.type_name}"
        )
    total_missing = sum(s.missing for s in stats.values())
    total = sum(s.received for s in stats.values())
    lines.append(f"{'total':<32} {total:>9} {total_missing:>8}")
    return "\n".join(lines)


# -- schemas and stamps --------------------------------------------------------------------


def leads_with_stamp(type_name: str) -> bool:
    """Whether the type's first field is a Header or a Time (its stamp leads the CDR)."""
    fields = message_def(type_name).fields
    return bool(fields) and not fields[0].is_array and fields[0].type in _STAMP_LEADERS


def cdr_stamp_ns(payload: bytes) -> int | None:
    """The leading builtin_interfaces/Time of a CDR payload, in ns (None if too short).

    For every stamped type the stamp (int32 sec, uint32 nanosec) is the first 8 bytes after
    the 4-byte encapsulation header; byte 1 of that header says the byte order.
    """
    if len(payload) < 12:
        return None
    sec, nsec = (_STAMP_LE if payload[1] & 1 else _STAMP_BE).unpack_from(payload, 4)
    return max(0, sec * 1_000_000_000 + nsec)


def absurd_reason(topic: str, robot: str, payload: bytes) -> str | None:
    """Why a robot's pose, goal, scan or command makes no sense, or None (also for other
    topics and for payloads that do not decode: those are recorded as they came)."""
    try:
        if topic == "pose":
            _, _, (x, y, z, *q) = peek_pose_raw(payload)
            return validate.pose(peek_frame_id(payload), x, y, z, tuple(q))
        if topic == "goal":
            p = codec.decode("geometry_msgs/msg/PointStamped", payload)
            return validate.goal(p.header.frame_id, p.point.x, p.point.y)
        if topic == "scan":
            _, _, scan_time, ranges = peek_scan(payload)
            return validate.scan(peek_frame_id(payload), robot, ranges, ranges.size, scan_time)
        if topic == "cmd_vel":
            _, _, v, w = peek_twist(payload)
            return validate.command(peek_frame_id(payload), robot, v, w, v_max=1e3, omega_max=1e3)
    except codec.DecodeError:
        return None
    return None


# -- derived transforms --------------------------------------------------------------------


def tf_from_pose(robot: str, payload: bytes) -> bytes:
    """CDR bytes of a TFMessage with the transform header.frame_id -> ``robot`` of a pose.

    ``payload`` is a CDR geometry_msgs/msg/PoseStamped; the transform has the pose's stamp,
    parent frame = the pose's frame ("world" when empty) and child frame = ``robot``.
    """

    pose = codec.decode(POSE_TYPE, payload)
    header = pose.header
    if not header.frame_id:
        header = messages.Header(stamp=header.stamp, frame_id="world")
    transform = messages.TransformStamped(
        header=header,
        child_frame_id=robot,
        transform=messages.Transform(
            translation=messages.Vector3(
                x=pose.pose.position.x, y=pose.pose.position.y, z=pose.pose.position.z
            ),
            rotation=pose.pose.orientation,
        ),
    )
    return codec.encode(messages.TFMessage(transforms=[transform]))


# -- the writer ----------------------------------------------------------------------------


@dataclass
class _Channel:
    id: int
    stamped: bool
    robot: str
    type_name: str
    stats: TopicStats


def _as_str_dict(data: Mapping[str, Any]) -> dict[str, str]:
    return {str(k): v if isinstance(v, str) else json.dumps(v) for k, v in data.items()}


class LogWriter:
    """Writes Zenoh samples into one MCAP file. Not thread-safe: use it from one thread.

    ``path``: the .mcap file (parent directories are created). ``prefix``: the key prefix
    of the run (keys are parsed relative to it). ``metadata``: written as the metadata
    record :data:`METADATA_NAME` (values that are not strings are JSON-encoded), with
    ``prefix`` added. ``chunk_size`` in bytes (uncompressed), ``flush_interval`` in
    seconds: the longest time a written message may stay in memory. ``derive_tf``: write
    a TFMessage on :data:`TF_TOPIC` for every pose (until a TFMessage arrives on the wire,
    which makes derived ones redundant). A key outside the layout of ``wire`` (default the
    bridge layout of ``prefix``) is not written, but counted in :attr:`unrecognised` and
    reported once on stderr. Channels are named as the wire names them: the key on the
    bridge wire, the ROS topic (``/tb0/scan``) on the ros2 wire, as ``ros2 bag`` would.
    """

    def __init__(
        self,
        path: str | os.PathLike[str],
        *,
        prefix: str = "zencbf",
        metadata: Mapping[str, Any] | None = None,
        chunk_size: int = DEFAULT_CHUNK_SIZE,
        compression: str = "zstd",
        flush_interval: float = DEFAULT_FLUSH_INTERVAL,
        derive_tf: bool = True,
        wire: Wire | None = None,
    ) -> None:
        if chunk_size <= 0 or chunk_size > 64 * 1024 * 1024:
            raise ValueError(f"chunk_size must be in (0, 64 MiB], got {chunk_size}")
        if compression not in ("zstd", "lz4", "none"):
            raise ValueError(f"compression must be 'zstd', 'lz4' or 'none', got {compression!r}")
        self.path = os.fspath(path)
        self.prefix = prefix
        self.wire = wire or BridgeWire(prefix)
        # the ros2 wire carries the world's /tf itself: deriving it would duplicate it
        self.derive_tf = derive_tf and self.wire.name != "ros2"
        self.flush_interval_ns = int(flush_interval * 1e9)
        parent = os.path.dirname(os.path.abspath(self.path))
        os.makedirs(parent, exist_ok=True)
        self._file = open(self.path, "wb")
        self._writer = Writer(
            self._file,
            chunk_size=1 << 62,  # chunks are closed here, before they would outgrow chunk_size
            compression={
                "zstd": CompressionType.ZSTD,
                "lz4": CompressionType.LZ4,
                "none": CompressionType.NONE,
            }[compression],
        )
        self._writer.start(profile="ros2", library="zencbf-recorder")
        self._schemas: dict[str, int] = {}
        self._channels: dict[str, _Channel | None] = {}
        self._tf_channel: int | None = None
        self._tf_failures = 0
        self.unrecognised: dict[str, int] = {}
        self.chunk_size = chunk_size
        self._chunk_bytes = 0  # bytes of records in the open chunk (exact, as MCAP counts)
        self._unflushed = 0
        self._last_flush = time.monotonic_ns()
        self._closed = False
        self.started_ns = time.time_ns()
        meta = {"prefix": prefix, **_as_str_dict(metadata or {})}
        meta.update(_wire_metadata(self.wire))
        self._writer.add_metadata(METADATA_NAME, meta)
        self.flush()

    # -- channels --

    def _schema_id(self, type_name: str) -> int:
        schema_id = self._schemas.get(type_name)
        if schema_id is None:
            data = ros2msg_definition(type_name).encode()
            self._reserve(9 + 2 + 4 + len(type_name.encode()) + 4 + 7 + 4 + len(data))
            schema_id = self._writer.register_schema(type_name, "ros2msg", data)
            self._schemas[type_name] = schema_id
        return schema_id

    def _channel(self, key: str) -> _Channel | None:
        try:
            return self._channels[key]
        except KeyError:
            pass
        try:
            robot, topic = self.wire.parse_key(key)
            type_name = message_type_for_topic(topic)
        except ValueError as exc:  # a foreign key on our prefix: say so once, keep counting
            print(f"recorder: not recording {key!r}: {exc}", file=sys.stderr)
            self._channels[key] = None
            return None
        schema_id = self._schema_id(type_name)
        name = self.wire.channel_name(key)
        channel_id = self._register_channel(name, schema_id, {"robot": robot, "topic": topic})
        stats = TopicStats(name, type_name, seq_base=self.wire.first_seq)
        channel = _Channel(channel_id, leads_with_stamp(type_name), robot, type_name, stats)
        self._channels[key] = channel
        return channel

    # -- writing --

    def write(self, key: str, payload: bytes, *, log_time: int, seq: int | None = None) -> bool:
        """Write one sample received at ``log_time`` (ns); False if its key is not ours.

        ``seq`` is the publisher's sequence number (from the sample attachment) or None.
        Flushes when the last flush is older than ``flush_interval``.
        """
        channel = self._channel(key)
        if channel is None:
            self.unrecognised[key] = self.unrecognised.get(key, 0) + 1
            self.maybe_flush()
            return False
        publish_time = cdr_stamp_ns(payload) if channel.stamped else None
        if publish_time is None:
            publish_time = log_time
        stats = channel.stats
        stats.count(seq, len(payload), log_time)
        sequence = (seq if seq is not None else stats.received) & 0xFFFFFFFF
        self._add_message(channel.id, log_time, payload, publish_time, sequence)
        absurd = absurd_reason(key.rpartition("/")[2], channel.robot, payload)
        if absurd is not None:  # recorded as it came; counted, said once, no transform from it
            stats.absurd += 1
            if stats.absurd == 1:
                print(f"recorder: an absurd message on {key}: {absurd}", file=sys.stderr)
        elif channel.type_name == TF_TYPE:
            self.derive_tf = False  # the wire carries transforms itself: do not duplicate them
        elif self.derive_tf and channel.type_name == POSE_TYPE:
            self._write_tf(channel, payload, log_time, publish_time)
        self.maybe_flush()
        return True

    def _write_tf(self, channel: _Channel, payload: bytes, log_time: int, stamp: int) -> None:
        try:
            data = tf_from_pose(channel.robot, payload)
        except Exception as exc:
            self._tf_failures += 1
            if self._tf_failures == 1:
                print(f"recorder: no transform from {channel.stats.key}: {exc}", file=sys.stderr)
            return
        if self._tf_channel is None:
            self._tf_channel = self._register_channel(
                TF_TOPIC, self._schema_id(TF_TYPE), {"derived": "true"}
            )
        self._add_message(self._tf_channel, log_time, data, stamp, 0)

    def _reserve(self, nbytes: int) -> None:
        """Close the open chunk first if ``nbytes`` more would make it exceed chunk_size."""
        if self._chunk_bytes + nbytes > self.chunk_size and self._unflushed:
            self.flush()
        self._chunk_bytes += nbytes

    def _register_channel(self, topic: str, schema_id: int, metadata: dict[str, str]) -> int:
        size = 9 + 2 + 2 + 4 + len(topic.encode()) + 4 + 3 + 4
        size += sum(8 + len(k.encode()) + len(v.encode()) for k, v in metadata.items())
        self._reserve(size)
        return self._writer.register_channel(topic, "cdr", schema_id, metadata)

    def _add_message(
        self, channel_id: int, log_time: int, data: bytes, publish_time: int, sequence: int
    ) -> None:
        self._reserve(9 + 22 + len(data))
        self._writer.add_message(channel_id, log_time, data, publish_time, sequence)
        self._unflushed += 1

    def maybe_flush(self, now_ns: int | None = None) -> None:
        """Flush if messages are pending and the last flush is older than flush_interval."""
        if not self._unflushed:
            return
        now = time.monotonic_ns() if now_ns is None else now_ns
        if now - self._last_flush >= self.flush_interval_ns:
            self.flush()

    def flush(self) -> None:
        """Close the open chunk and hand everything written so far to the OS."""
        self._writer.flush()
        if self._unflushed:
            self._chunk_bytes = 0  # the chunk was closed (a chunk without messages is kept)
        self._unflushed = 0
        self._last_flush = time.monotonic_ns()

    def add_metadata(self, name: str, data: Mapping[str, Any]) -> None:
        """Write a metadata record (non-string values are JSON-encoded) and flush."""
        self._writer.add_metadata(name, _as_str_dict(data))
        self.flush()

    def stats(self) -> dict[str, TopicStats]:
        """Per-channel accounting, by channel name (the key on the bridge wire, the ROS topic
        on ros2); live objects: copy them if another thread reads them."""
        return {c.stats.key: c.stats for c in self._channels.values() if c is not None}

    def close(self) -> None:
        """Append the accounting record, write index and summary, close the file."""
        if self._closed:
            return
        self._closed = True
        try:
            self._writer.add_metadata(
                STATS_METADATA_NAME,
                {
                    "started_ns": str(self.started_ns),
                    "stopped_ns": str(time.time_ns()),
                    "topics": json.dumps({k: s.to_dict() for k, s in self.stats().items()}),
                    "unrecognised": json.dumps(self.unrecognised),
                },
            )
            self._writer.finish()
        finally:
            self._file.close()

    def __enter__(self) -> LogWriter:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()


# -- the Zenoh recorder --------------------------------------------------------------------


def seq_attachment(seq: int) -> bytes:
    """The attachment carrying publisher sequence number ``seq`` (8-byte LE uint64)."""
    return _SEQ.pack(seq)


def recorded_prefix(metadata: Mapping[str, Mapping[str, str]], first_topic: str) -> str:
    """The key prefix a log was recorded under: from its :data:`METADATA_NAME` record, else
    the first segment of its first topic (logs not written by this recorder)."""
    prefix = metadata.get(METADATA_NAME, {}).get("prefix")
    return prefix if prefix is not None else first_topic.lstrip("/").split("/", 1)[0]


def recorded_wire(metadata: Mapping[str, Mapping[str, str]]) -> Ros2Wire | None:
    """The ros2 wire a log was recorded on (from its :data:`METADATA_NAME` record), or None
    for a log of the bridge wire (whose channels are named by their keys)."""
    meta = metadata.get(METADATA_NAME, {})
    if meta.get("wire") != "ros2":
        return None
    where = (meta.get("namespace", ""), meta.get("domain", "0"))
    wire = _ROS2_WIRES.get(where)
    if wire is None:
        wire = _ROS2_WIRES[where] = Ros2Wire(*where)
    return wire


_ROS2_WIRES: dict[tuple[str, str], Ros2Wire] = {}


def recorded_owner_topic(
    metadata: Mapping[str, Mapping[str, str]], channel_topic: str
) -> tuple[str, str]:
    """(robot or ``"world"``, topic) of a recorded channel, on either wire (ValueError if
    the channel is not one of the run's)."""
    wire = recorded_wire(metadata)
    if wire is not None:
        return wire.parse_topic(channel_topic)
    return parse_key(recorded_prefix(metadata, channel_topic), channel_topic)


def _wire_metadata(wire: Wire) -> dict[str, str]:
    """What a log records of its wire, so replay can put it back on the same keys."""
    meta = {"wire": wire.name}
    if wire.name == "ros2":
        meta.update(namespace=wire.namespace, domain=str(wire.domain))
    return meta


def seq_from_attachment(attachment: bytes | None) -> int | None:
    """The publisher sequence number of an 8-byte little-endian uint64 attachment."""
    if attachment is None or len(attachment) != _SEQ.size:
        return None
    return _SEQ.unpack(attachment)[0]


_STOP = object()


class Recorder:
    """Records every sample on ``<prefix>/**`` of ``session`` into ``path`` (see LogWriter).

    Recording starts on construction; :meth:`close` (or leaving the ``with`` block)
    stops the subscriber, writes what is queued and finalises the file. The subscriber
    callback only timestamps and queues each sample; a background thread writes.
    Extra keyword arguments go to :class:`LogWriter`.
    """

    def __init__(
        self,
        path: str | os.PathLike[str],
        *,
        session: Any,
        prefix: str = "zencbf",
        metadata: Mapping[str, Any] | None = None,
        wire: Wire | None = None,
        **writer_options: Any,
    ) -> None:
        self.path = os.fspath(path)
        self.prefix = prefix
        self.wire = wire = wire or BridgeWire(prefix)
        self._writer = LogWriter(
            path, prefix=prefix, metadata=metadata, wire=wire, **writer_options
        )
        self._queue: queue.SimpleQueue[Any] = queue.SimpleQueue()
        self._lock = threading.Lock()
        self._snapshot: dict[str, TopicStats] = {}
        self._error: BaseException | None = None
        self._closed = False
        writing = self._writing = threading.Event()  # cleared if the writer thread fails
        writing.set()
        self._thread = threading.Thread(target=self._run, name="zencbf-recorder", daemon=True)
        self._thread.start()
        put = self._queue.put
        now = time.time_ns

        def on_sample(sample: Any) -> None:
            t = now()
            if not writing.is_set():
                return  # the writer failed: do not pile samples up in memory
            attachment = sample.attachment
            put(
                (
                    str(sample.key_expr),
                    sample.payload.to_bytes(),
                    t,
                    None if attachment is None else attachment.to_bytes(),
                )
            )

        self._subscriber = session.declare_subscriber(wire.everything_key(), on_sample)

    def _run(self) -> None:
        writer = self._writer
        timeout = writer.flush_interval_ns / 1e9
        try:
            while True:
                try:
                    item = self._queue.get(timeout=timeout)
                except queue.Empty:
                    writer.maybe_flush()
                    self._publish_stats()
                    continue
                if item is _STOP:
                    break
                if callable(item):
                    item(writer)
                    continue
                key, payload, log_time, attachment = item
                writer.write(key, payload, log_time=log_time, seq=self.wire.seq_of(attachment))
                if writer._unflushed == 0:
                    self._publish_stats()
        except BaseException as exc:  # keep the file finalisable and tell the owner
            self._writing.clear()
            self._error = exc
            print(f"recorder: writing {self.path} failed: {exc!r}", file=sys.stderr)
        try:
            writer.close()
        except Exception as exc:  # e.g. the disk went away; the first error is the story
            self._writing.clear()
            self._error = self._error or exc
        self._publish_stats()

    def _publish_stats(self) -> None:
        snapshot = {k: TopicStats(**asdict(s)) for k, s in self._writer.stats().items()}
        with self._lock:
            self._snapshot = snapshot

    def stats(self) -> dict[str, TopicStats]:
        """Per-key accounting as of the last flush (at most flush_interval old)."""
        with self._lock:
            return dict(self._snapshot)

    def sync(self, timeout: float = 5.0) -> bool:
        """Wait until everything queued so far is written and flushed; False on timeout."""
        done = threading.Event()

        def mark(writer: LogWriter) -> None:
            writer.flush()
            self._publish_stats()
            done.set()

        if self._closed:
            return True
        self._queue.put(mark)
        return done.wait(timeout)

    def add_metadata(self, name: str, data: Mapping[str, Any]) -> None:
        """Queue a metadata record (e.g. the run's summary) to be written in order."""
        self._queue.put(lambda writer: writer.add_metadata(name, data))

    def close(self, timeout: float = 30.0) -> None:
        """Stop recording, write what is queued, write index and summary, close the file."""
        if self._closed:
            return
        self._closed = True
        try:
            self._subscriber.undeclare()
        except Exception:  # the session may already be closed; the queue is what matters
            pass
        self._queue.put(_STOP)
        self._thread.join(timeout)
        if self._thread.is_alive():
            raise RuntimeError(f"recorder did not finish writing {self.path} within {timeout} s")
        if self._error is not None:
            raise RuntimeError(f"recording {self.path} failed: {self._error!r}") from self._error

    def __enter__(self) -> Recorder:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()
