"""Read a few fields of a CDR message in place, without decoding all of it.

A full :func:`schemas.codec.decode` of a ``FilterRecord`` builds its arrays of kept
LiDAR points; processes that only need the stamp and a few numbers (the world's
bookkeeping, the suite's observer) read them here in a microsecond or two. Layouts
follow the ``.msg`` definitions in ``schemas/msg``; a test checks every peek against
the full decoder.
"""

from __future__ import annotations

import math
import struct
from dataclasses import dataclass

from schemas.codec import DecodeError

FILTER, POSE = "zencbf_msgs/msg/FilterRecord", "geometry_msgs/msg/PoseStamped"
_CDR_LE = b"\x00\x01"
_STAMP = struct.Struct("<iI")
_U32 = struct.Struct("<I")
_FILTER_SCALARS = struct.Struct("<5d")  # h, grad_h[2], k_cir, k_sts
_TWO_VECTORS = struct.Struct("<4d")  # u_nom[2], u[2]
_XY = struct.Struct("<2d")


def _aligned(pos: int, size: int) -> int:
    """``pos`` moved up to a multiple of ``size``, counted after the 4-byte CDR header."""
    return pos + (-(pos - 4)) % size


def _string_end(data: bytes, pos: int) -> tuple[int, int]:
    """(start of the characters, end past the string) of the CDR string at ``pos``."""
    pos = _aligned(pos, 4)
    n = _U32.unpack_from(data, pos)[0]
    if n == 0 or pos + 4 + n > len(data):
        raise struct.error(f"string length {n} at byte {pos} does not fit")
    return pos + 4, pos + 4 + n


@dataclass(frozen=True)
class FilterPeek:
    """The bookkeeping fields of a ``zencbf_msgs/msg/FilterRecord`` (m/s for u, u_nom)."""

    sec: int
    nanosec: int
    variant: str
    k_sts: float
    hold: bool
    u_nom: tuple[float, float]
    u: tuple[float, float]

    @property
    def stamp(self) -> float:
        """The stamp in seconds."""
        return self.sec + self.nanosec * 1e-9

    @property
    def speed(self) -> float:
        """|u| (m/s)."""
        return math.hypot(*self.u)

    @property
    def nominal_speed(self) -> float:
        """|u_nom| (m/s)."""
        return math.hypot(*self.u_nom)


def peek_filter(data: bytes) -> FilterPeek:
    """Stamp, variant, k_sts, hold, u_nom and u of a CDR ``FilterRecord``.

    Raises:
        DecodeError: not little-endian CDR, or too short for these fields.
    """
    if data[:2] != _CDR_LE:
        raise DecodeError(FILTER, "", 0, "not a little-endian CDR payload")
    try:
        sec, nsec = _STAMP.unpack_from(data, 4)
        _, pos = _string_end(data, 12)  # header.frame_id
        pos = _aligned(pos, 4) + 4  # seq
        v0, pos = _string_end(data, pos)  # variant
        variant = bytes(data[v0 : pos - 1]).decode("utf-8")
        pos = _aligned(pos, 8)
        k_sts = _FILTER_SCALARS.unpack_from(data, pos)[4]
        pos += _FILTER_SCALARS.size
        hold = data[pos] != 0
        n0, n1, u0, u1 = _TWO_VECTORS.unpack_from(data, _aligned(pos + 1, 8))
    except (struct.error, IndexError, UnicodeDecodeError) as exc:
        raise DecodeError(FILTER, "", len(data), str(exc)) from None
    return FilterPeek(sec, nsec, variant, k_sts, bool(hold), (n0, n1), (u0, u1))


def peek_pose_xy(data: bytes) -> tuple[float, float, float]:
    """``(stamp s, x m, y m)`` of a CDR ``PoseStamped``.

    Raises:
        DecodeError: not little-endian CDR, or too short.
    """
    if data[:2] != _CDR_LE:
        raise DecodeError(POSE, "", 0, "not a little-endian CDR payload")
    try:
        sec, nsec = _STAMP.unpack_from(data, 4)
        x, y = _XY.unpack_from(data, _aligned(_string_end(data, 12)[1], 8))
    except struct.error as exc:
        raise DecodeError(POSE, "", len(data), str(exc)) from None
    return sec + nsec * 1e-9, x, y
