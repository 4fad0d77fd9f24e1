"""Encoders of the messages sent every tick, without building message objects.

Each encoder is made once per frame (the ``frame_id`` string goes into a precompiled
``struct.Struct`` with its padding) and then packs one message per call. The bytes are
exactly what :func:`schemas.codec.encode` writes for the message the matching helper
of :mod:`schemas.helpers` builds (a test checks every one against it); only the hot
paths (the world's poses and scans, an agent's filter records) use them (an agent's
commands go through the generic encoder).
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


_STAMP_COUNT = struct.Struct("<4siII")  # CDR header, stamp, frame_id count
_U32_U32 = struct.Struct("<II")
_U32 = struct.Struct("<I")
_F64 = struct.Struct("<d")
_I8 = struct.Struct("<b")
# h, grad_h[2], k_cir, k_sts, hold (+7 pad), u_nom[2], u[2], v, omega, n_points, points count
_RECORD_MIDDLE = struct.Struct("<5d?7x6dII")
_PAD = bytes(8)


class FilterRecordEncoder:
    """``FilterRecord`` bytes, the same as :func:`schemas.codec.encode` of the message.

    For the records an agent writes every step: the strings (robot, variant, status,
    reason, mode, event) repeat, so their encoded forms are kept. Checks less than the
    generic encoder (the agent builds its records itself): a string with a NUL or
    ``points`` of the wrong shape raise ``ValueError``; other wrong types raise what
    ``struct`` raises (a ``sense`` outside int8 included).
    """

    def __init__(self) -> None:
        self._strings: dict[str, bytes] = {}

    def _string(self, text: str) -> bytes:
        data = self._strings.get(text)
        if data is None:
            if "\0" in text:
                raise ValueError(f"a string cannot contain NUL characters: {text!r}")
            data = text.encode("utf-8") + b"\0"
            if len(self._strings) < 256:
                self._strings[text] = data
        return data

    def encode(self, m: Any) -> bytes:
        """The CDR bytes of ``m``, a :class:`schemas.messages.FilterRecord`."""
        stamp, frame = m.header.stamp, self._string(m.header.frame_id)
        variant, status, reason = self._string(m.variant), self._string(m.status), m.reason
        points = np.asarray(m.points, dtype="<f4")
        if points.ndim != 1:
            raise ValueError(f"points must have shape (2 * n_points,), got {points.shape}")
        g, n, u = m.grad_h, m.u_nom, m.u
        pos = 16 + len(frame)
        pad1 = -(pos - 4) & 3
        pos += pad1 + 8 + len(variant)
        pad2 = -(pos - 4) & 7
        pos += pad2 + _RECORD_MIDDLE.size + 4 * points.shape[0]
        pad3 = -(pos - 4) & 3
        reason = self._string(reason)
        pos += pad3 + 4 + len(status)
        pad4 = -(pos - 4) & 3
        pos += pad4 + 4 + len(reason)
        pad5 = -(pos - 4) & 7
        mode, event = self._string(m.mode), self._string(m.event)
        # solve_time_us ends 8-aligned: mode's count needs no padding, sense (int8) none
        # after mode's bytes, event's count is 4-aligned after sense
        pos += pad5 + 8 + 4 + len(mode) + 1
        pad6 = -(pos - 4) & 3
        return b"".join(
            (
                _STAMP_COUNT.pack(CDR_LE_HEADER, stamp.sec, stamp.nanosec, len(frame)),
                frame,
                _PAD[:pad1],
                _U32_U32.pack(m.seq, len(variant)),
                variant,
                _PAD[:pad2],
                _RECORD_MIDDLE.pack(
                    m.h,
                    g[0],
                    g[1],
                    m.k_cir,
                    m.k_sts,
                    m.hold,
                    n[0],
                    n[1],
                    u[0],
                    u[1],
                    m.v,
                    m.omega,
                    m.n_points,
                    points.shape[0],
                ),
                points.tobytes(),
                _PAD[:pad3],
                _U32.pack(len(status)),
                status,
                _PAD[:pad4],
                _U32.pack(len(reason)),
                reason,
                _PAD[:pad5],
                _F64.pack(m.solve_time_us),
                _U32.pack(len(mode)),
                mode,
                _I8.pack(m.sense),
                _PAD[:pad6],
                _U32.pack(len(event)),
                event,
            )
        )
