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

import numpy as np

from schemas.codec import DecodeError
from schemas.helpers import yaw_from_quaternion

FILTER, POSE = "zencbf_msgs/msg/FilterRecord", "geometry_msgs/msg/PoseStamped"
_CDR_LE = b"\x00\x01"
_STAMP = struct.Struct("<iI")
_U32 = struct.Struct("<I")
_I8 = struct.Struct("<b")
_FILTER_SCALARS = struct.Struct("<5d")  # h, grad_h[2], k_cir, k_sts
_TWO_VECTORS = struct.Struct("<4d")  # u_nom[2], u[2]


def _aligned(pos: int, size: int) -> int:
    """``pos`` moved up to a multiple of ``size``, counted after the 4-byte CDR header."""
    return pos + (-(pos - 4)) % size


def _string(data: bytes, pos: int) -> tuple[str, int]:
    """``(text, position past it)`` of the CDR string whose length is at ``pos`` (aligned
    to 4 here), checked as the full decoder checks a string: the length fits, a
    non-empty string ends in NUL and is UTF-8, and a length of 0 is the empty string.

    The one string reader of this module (every header's ``frame_id`` included).

    Raises:
        struct.error, IndexError, UnicodeDecodeError: where the full decoder refuses.
    """
    pos = _aligned(pos, 4)
    (n,) = _U32.unpack_from(data, pos)
    start = pos + 4
    if n > len(data) - start:
        raise struct.error(f"string of {n} bytes at byte {pos} does not fit")
    if n == 0:
        return "", start
    if data[start + n - 1] != 0:
        raise struct.error(f"string at byte {pos} is not NUL-terminated")
    return bytes(data[start : start + n - 1]).decode("utf-8"), start + n


def _past_string(data: bytes, pos: int) -> int:
    """The position past the CDR string whose length is at ``pos`` (aligned to 4 here),
    without reading its text (only that it fits).

    Raises:
        struct.error: the string does not fit.
    """
    pos = _aligned(pos, 4)
    (n,) = _U32.unpack_from(data, pos)
    if n > len(data) - pos - 4:
        raise struct.error(f"string of {n} bytes at byte {pos} does not fit")
    return pos + 4 + n


@dataclass(frozen=True)
class FilterPeek:
    """The bookkeeping fields of a ``zencbf_msgs/msg/FilterRecord`` (m/s for u, u_nom;
    ``sense`` +1, -1 or 0 = not reported, as sent)."""

    sec: int
    nanosec: int
    variant: str
    k_sts: float
    hold: bool
    u_nom: tuple[float, float]
    u: tuple[float, float]
    status: str = ""
    mode: str = ""
    sense: int = 0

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
    """Stamp, variant, k_sts, hold, u_nom, u, status, mode and sense of a CDR
    ``FilterRecord`` (``reason`` is skipped, the ``event`` after them not read).

    Raises:
        DecodeError: not little-endian CDR, or too short for these fields.
    """
    if data[:2] != _CDR_LE:
        raise DecodeError(FILTER, "", 0, "not a little-endian CDR payload")
    try:
        sec, nsec = _STAMP.unpack_from(data, 4)
        _, pos = _string(data, 12)  # header.frame_id
        pos = _aligned(pos, 4) + 4  # seq
        variant, pos = _string(data, pos)
        pos = _aligned(pos, 8)
        k_sts = _FILTER_SCALARS.unpack_from(data, pos)[4]
        pos += _FILTER_SCALARS.size
        hold = data[pos] != 0
        pos = _aligned(pos + 1, 8)
        n0, n1, u0, u1 = _TWO_VECTORS.unpack_from(data, pos)
        pos += _TWO_VECTORS.size + 16 + 4  # v, omega, n_points
        (count,) = _U32.unpack_from(data, pos)  # points
        status, pos = _string(data, pos + 4 + 4 * count)
        pos = _past_string(data, pos)  # reason, not read
        mode, pos = _string(data, _aligned(pos, 8) + 8)  # after solve_time_us
        (sense,) = _I8.unpack_from(data, pos)
    except (struct.error, IndexError, UnicodeDecodeError) as exc:
        raise DecodeError(FILTER, "", len(data), str(exc)) from None
    return FilterPeek(
        sec, nsec, variant, k_sts, bool(hold), (n0, n1), (u0, u1), status, mode, sense
    )


_POSE_FIELDS = struct.Struct("<7d")  # position x, y, z; orientation x, y, z, w
_SCAN_FIELDS = struct.Struct("<7fI")  # angle_min ... range_max, then the ranges count
_TWIST_FIELDS = struct.Struct("<6d")  # linear x, y, z; angular x, y, z
SCAN, TWIST = "sensor_msgs/msg/LaserScan", "geometry_msgs/msg/TwistStamped"


def _header_end(data: bytes) -> int:
    """Position past a header's ``frame_id`` (which starts at byte 12)."""
    return _string(data, 12)[1]


def _peek_fixed(data: bytes, kind: str, fields: struct.Struct) -> tuple[int, int, tuple]:
    """``(sec, nanosec, values)`` of a stamped message whose body after the header is the
    fixed, 8-aligned ``fields``; :class:`DecodeError` (naming ``kind``) where the full
    decoder would raise."""
    if data[:2] != _CDR_LE:
        raise DecodeError(kind, "", 0, "not a little-endian CDR payload")
    try:
        sec, nsec = _STAMP.unpack_from(data, 4)
        return sec, nsec, fields.unpack_from(data, _aligned(_header_end(data), 8))
    except (struct.error, IndexError, UnicodeDecodeError) as exc:
        raise DecodeError(kind, "", len(data), str(exc)) from None


def peek_pose(data: bytes) -> tuple[int, int, float, float, float]:
    """``(sec, nanosec, x m, y m, yaw rad)`` of a CDR ``PoseStamped``.

    The yaw is :func:`schemas.helpers.yaw_of` of the quaternion, bit for bit.

    Raises:
        DecodeError: where the full decoder would.
    """
    sec, nsec, (x, y, _, qx, qy, qz, qw) = _peek_fixed(data, POSE, _POSE_FIELDS)
    return sec, nsec, x, y, yaw_from_quaternion(qx, qy, qz, qw)


def peek_pose_xy(data: bytes) -> tuple[float, float, float]:
    """``(stamp s, x m, y m)`` of a CDR ``PoseStamped``; read as :func:`peek_pose` reads it.

    Raises:
        DecodeError: where the full decoder would.
    """
    sec, nsec, (x, y, *_) = _peek_fixed(data, POSE, _POSE_FIELDS)
    return sec + nsec * 1e-9, x, y


def peek_scan(data: bytes) -> tuple[int, int, float, np.ndarray]:
    """``(sec, nanosec, scan_time s, ranges)`` of a CDR ``LaserScan``.

    ``ranges``: a float32 array of shape (n_rays,) (m), a copy the caller may keep.

    Raises:
        DecodeError: where the full decoder would (the intensities are checked, not read).
    """
    if data[:2] != _CDR_LE:
        raise DecodeError(SCAN, "", 0, "not a little-endian CDR payload")
    try:
        sec, nsec = _STAMP.unpack_from(data, 4)
        pos = _aligned(_header_end(data), 4)
        *fields, n = _SCAN_FIELDS.unpack_from(data, pos)
        pos += _SCAN_FIELDS.size
        if n * 4 > len(data) - pos:
            raise struct.error(f"{n} ranges do not fit in the {len(data) - pos} bytes left")
        ranges = np.frombuffer(data, "<f4", n, pos).copy()
        pos += 4 * n
        (n_int,) = _U32.unpack_from(data, pos)
        if n_int * 4 > len(data) - pos - 4:
            raise struct.error(f"{n_int} intensities do not fit in the bytes left")
    except (struct.error, IndexError, UnicodeDecodeError) as exc:
        raise DecodeError(SCAN, "", len(data), str(exc)) from None
    return sec, nsec, fields[4], ranges


def peek_twist(data: bytes) -> tuple[int, int, float, float]:
    """``(sec, nanosec, v m/s, omega rad/s)`` of a CDR ``TwistStamped`` (linear.x, angular.z).

    Raises:
        DecodeError: where the full decoder would.
    """
    sec, nsec, (v, _, _, _, _, w) = _peek_fixed(data, TWIST, _TWIST_FIELDS)
    return sec, nsec, v, w


def peek_pose_raw(data: bytes) -> tuple[int, int, tuple[float, ...]]:
    """``(sec, nanosec, (x, y, z m, qx, qy, qz, qw))`` of a CDR ``PoseStamped``, the
    quaternion as sent (for checking it is one; :func:`peek_pose` gives the yaw).

    Raises:
        DecodeError: where the full decoder would.
    """
    return _peek_fixed(data, POSE, _POSE_FIELDS)


def peek_frame_id(data: bytes) -> str:
    """``header.frame_id`` of a CDR message that starts with a ``std_msgs/Header``.

    Raises:
        DecodeError: not little-endian CDR, or the frame_id does not fit or is not UTF-8.
    """
    if data[:2] != _CDR_LE:
        raise DecodeError("std_msgs/msg/Header", "", 0, "not a little-endian CDR payload")
    try:
        end = _header_end(data)
        return bytes(data[16 : max(16, end - 1)]).decode("utf-8")
    except (struct.error, IndexError, UnicodeDecodeError) as exc:
        raise DecodeError("std_msgs/msg/Header", "", len(data), str(exc)) from None
