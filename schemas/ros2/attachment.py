"""The attachment rmw_zenoh puts on every sample, and reads back (33 bytes).

rmw_zenoh serialises it with Zenoh's serializer: the sequence number (int64 LE, the
publisher's first sample is 1), the source timestamp (int64 LE, ns since the Unix epoch)
and the 16-byte publisher GID as a sequence, i.e. preceded by its length as a LEB128
varint (one byte, 0x10). Its subscribers drop a sample without it, and a malformed one
makes the deserializer throw inside a C callback, which can abort the ROS process.
"""

from __future__ import annotations

import struct
from typing import NamedTuple

GID_SIZE = 16
ATTACHMENT_SIZE = 8 + 8 + 1 + GID_SIZE
_HEAD = struct.Struct("<qq")


class Attachment(NamedTuple):
    """One decoded attachment: sequence number, source time (ns), publisher GID (16 bytes)."""

    seq: int
    timestamp_ns: int
    gid: bytes


def encode_attachment(seq: int, timestamp_ns: int, gid: bytes) -> bytes:
    """The 33 bytes of one sample's attachment (``ValueError`` for a GID not of 16 bytes)."""
    if len(gid) != GID_SIZE:
        raise ValueError(f"a publisher GID has {GID_SIZE} bytes, got {len(gid)}")
    return _HEAD.pack(seq, timestamp_ns) + bytes((GID_SIZE,)) + bytes(gid)


def decode_attachment(raw: bytes) -> Attachment:
    """Parse 33 attachment bytes; ``ValueError`` saying what is wrong for anything else."""
    if len(raw) != ATTACHMENT_SIZE:
        raise ValueError(f"an rmw_zenoh attachment has {ATTACHMENT_SIZE} bytes, got {len(raw)}")
    if raw[16] != GID_SIZE:
        raise ValueError(f"attachment GID length prefix is {raw[16]}, expected {GID_SIZE}")
    seq, ts = _HEAD.unpack_from(raw)
    return Attachment(seq, ts, bytes(raw[17:]))


def attachment_seq(raw: bytes | None) -> int | None:
    """The sequence number of an rmw_zenoh attachment, None when ``raw`` is not one."""
    if raw is None or len(raw) != ATTACHMENT_SIZE or raw[16] != GID_SIZE:
        return None
    return _HEAD.unpack_from(raw)[0]
