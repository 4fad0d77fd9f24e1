"""Encoders of the messages sent every tick, without building message objects.

Each encoder is made once per frame (the ``frame_id`` string goes into a precompiled
``struct.Struct`` with its padding) and then packs one message per call. The bytes are
exactly what :func:`schemas.codec.encode` writes for the message the matching helper
of :mod:`schemas.helpers` builds (a test checks every one against it); only the hot
paths (the world's poses and scans, an agent's commands) use them.
"""

from __future__ import annotations

import math
import struct
from typing import Any

import numpy as np

from schemas.codec import CDR_LE_HEADER
from schemas.messages import Time

_NO_INTENSITIES = bytes(4)  # an empty float32[] sequence: count 0


def _header_format(frame: str, align: int) -> tuple[str, bytes]:
    """The struct format of the 4-byte CDR header, the stamp and ``frame``, padded so that
    the next field starts ``align``-aligned; and the frame's bytes with their NUL."""
    data = frame.encode("utf-8")
    if b"\0" in data:
        raise ValueError(f"frame_id {frame!r} contains a NUL character")
    end = 16 + len(data) + 1  # header 4, stamp 8, count 4, characters and NUL
    pad = (-(end - 4)) % align
    return f"<4siII{len(data) + 1}s{pad}x", data + b"\0"


class PoseEncoder:
    """``PoseStamped`` bytes in ``frame``: the same as ``encode(pose_msg(t, frame, x, y, th))``."""

    def __init__(self, frame: str) -> None:
        fmt, self._frame = _header_format(frame, 8)
        self._s = struct.Struct(fmt + "7d")

    def encode(self, stamp: Time, x: float, y: float, theta: float) -> bytes:
        """Position (x, y) m, heading ``theta`` rad (a pure yaw quaternion), at ``stamp``."""
        half = 0.5 * float(theta)
        return self._s.pack(
            CDR_LE_HEADER,
            stamp.sec,
            stamp.nanosec,
            len(self._frame),
            self._frame,
            float(x),
            float(y),
            0.0,
            0.0,
            0.0,
            math.sin(half),
            math.cos(half),
        )


class TwistEncoder:
    """``TwistStamped`` bytes in ``frame``: the same as ``encode`` of a unicycle command
    (``twist_msg``) whose header is ``Header(stamp, frame)``."""

    def __init__(self, frame: str) -> None:
        fmt, self._frame = _header_format(frame, 8)
        self._s = struct.Struct(fmt + "6d")

    def encode(self, stamp: Time, v: float, omega: float) -> bytes:
        """Forward speed ``v`` m/s, turn rate ``omega`` rad/s, at ``stamp``."""
        return self._s.pack(
            CDR_LE_HEADER,
            stamp.sec,
            stamp.nanosec,
            len(self._frame),
            self._frame,
            float(v),
            0.0,
            0.0,
            0.0,
            0.0,
            float(omega),
        )


class ScanEncoder:
    """``LaserScan`` bytes in ``frame`` with fixed geometry: the same as ``encode`` of
    ``scan_msg(t, frame, ranges, angle_min=..., ...)`` without intensities."""

    def __init__(
        self,
        frame: str,
        *,
        angle_min: float,
        angle_increment: float,
        range_min: float,
        range_max: float,
        scan_time: float = 0.0,
        time_increment: float = 0.0,
    ) -> None:
        fmt, self._frame = _header_format(frame, 4)
        self._s = struct.Struct(fmt + "7fI")
        self._angles = (float(angle_min), float(angle_increment))
        self._rest = (float(time_increment), float(scan_time), float(range_min), float(range_max))

    def encode(self, stamp: Time, ranges: Any) -> bytes:
        """``ranges``: shape (n_rays,), m (cast to float32); ray j at angle_min + j * increment."""
        r = np.asarray(ranges, dtype="<f4")
        if r.ndim != 1:
            raise ValueError(f"ranges must have shape (n_rays,), got {r.shape}")
        a0, da = self._angles
        n = r.shape[0]
        head = self._s.pack(
            CDR_LE_HEADER,
            stamp.sec,
            stamp.nanosec,
            len(self._frame),
            self._frame,
            a0,
            float(a0 + max(n - 1, 0) * da),
            da,
            *self._rest,
            n,
        )
        return b"".join((head, r.tobytes(), _NO_INTENSITIES))
