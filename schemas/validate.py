"""Meaning checks: what a well-formed message can still get wrong.

The decoders (:mod:`schemas.codec`, :mod:`schemas.peek`) refuse bytes that are not the
message; these functions refuse messages whose values make no sense for a run: NaN or
infinite numbers, a goal or pose outside the scene, a scan of the wrong size or with
negative ranges, the wrong ``header.frame_id``, a stamp from the future or the far past,
a command beyond the limits. Each one is pure and cheap (no message objects, a few
microseconds) and returns ``None`` when the values are fine, or a short reason naming
the field and the value, e.g. ``"pose.position.x = nan is not finite"``.

Callers drop a message with a reason, count it per robot and kind, say so once, and
keep the last good value.

Units: positions m, speeds m/s, turn rates rad/s, stamps s (the run's simulated clock).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

#: |x| or |y| beyond this (m) is absurd anywhere, even when the scene is not known
FAR_M = 1.0e6
#: how far from a unit quaternion (|q| - 1) an orientation may be
QUATERNION_TOLERANCE = 1.0e-2
#: a scan_time (s) beyond this is absurd (a LiDAR turning once a minute)
MAX_SCAN_TIME_S = 60.0


@dataclass(frozen=True)
class Bounds:
    """An axis-aligned box of the plane (m): where goals and poses may be."""

    xmin: float
    ymin: float
    xmax: float
    ymax: float

    @classmethod
    def around(cls, points: np.ndarray, margin: float) -> Bounds:
        """The box around ``points`` (shape (N, 2), m) grown by ``margin`` m on every side."""
        pts = np.asarray(points, dtype=float).reshape(-1, 2)
        if not len(pts):
            raise ValueError("Bounds.around needs at least one point")
        lo, hi = pts.min(axis=0) - margin, pts.max(axis=0) + margin
        return cls(float(lo[0]), float(lo[1]), float(hi[0]), float(hi[1]))

    def contains(self, x: float, y: float) -> bool:
        """Whether (x, y) (m) is inside the box (edges included); False for NaN."""
        return self.xmin <= x <= self.xmax and self.ymin <= y <= self.ymax

    def __str__(self) -> str:
        return f"x in [{self.xmin:g}, {self.xmax:g}] m, y in [{self.ymin:g}, {self.ymax:g}] m"


#: the bounds used where the scene is not known: only absurd positions are refused
EVERYWHERE = Bounds(-FAR_M, -FAR_M, FAR_M, FAR_M)


def finite(field: str, *values: float) -> str | None:
    """``None`` when every value is a finite number; else which one of ``field`` is not.

    ``field`` names the values: one name, or several separated by commas
    (``"u_nom.x,u_nom.y"``) to name each value.
    """
    for i, v in enumerate(values):
        if not math.isfinite(v):
            names = field.split(",")
            name = names[i] if len(names) == len(values) else f"{field}[{i}]"
            return f"{name} = {v!r} is not finite"
    return None


def point(field: str, x: float, y: float, bounds: Bounds = EVERYWHERE) -> str | None:
    """``None`` when (x, y) (m) is finite and inside ``bounds``."""
    bad = finite(f"{field}.x,{field}.y", x, y)
    if bad is not None:
        return bad
    if not bounds.contains(x, y):
        return f"{field} ({x:g}, {y:g}) m is outside the scene's bounds ({bounds})"
    return None


def quaternion(field: str, qx: float, qy: float, qz: float, qw: float) -> str | None:
    """``None`` when the orientation is finite and a unit quaternion (within 1 %)."""
    bad = finite(f"{field}.x,{field}.y,{field}.z,{field}.w", qx, qy, qz, qw)
    if bad is not None:
        return bad
    norm = math.sqrt(qx * qx + qy * qy + qz * qz + qw * qw)
    if not abs(norm - 1.0) <= QUATERNION_TOLERANCE:
        return f"{field} has norm {norm:g}, not 1 (not a rotation)"
    return None


def frame(got: str, expected: str) -> str | None:
    """``None`` when ``header.frame_id`` is ``expected``."""
    if got != expected:
        return f"header.frame_id {got!r} is not {expected!r}"
    return None


def stamp(
    t: float, now: float, *, ahead: float, behind: float, what: str = "the clock"
) -> str | None:
    """``None`` when the stamp ``t`` (s) is at most ``ahead`` s after ``now`` and at most
    ``behind`` s before it. ``what`` names the reference in the reason."""
    if not math.isfinite(t):
        return f"header.stamp {t!r} is not finite"
    if t > now + ahead:
        return f"header.stamp {t:.3f} s is {t - now:.3f} s ahead of {what} ({now:.3f} s)"
    if t < now - behind:
        return f"header.stamp {t:.3f} s is {now - t:.3f} s behind {what} ({now:.3f} s)"
    return None


def pose(
    frame_id: str,
    x: float,
    y: float,
    z: float,
    q: tuple[float, float, float, float],
    bounds: Bounds = EVERYWHERE,
) -> str | None:
    """A ``PoseStamped`` of a robot: in frame "world", inside ``bounds``, a unit quaternion."""
    return (
        frame(frame_id, "world")
        or point("pose.position", x, y, bounds)
        or finite("pose.position.z", z)
        or quaternion("pose.orientation", *q)
    )


def goal(frame_id: str, x: float, y: float, bounds: Bounds = EVERYWHERE) -> str | None:
    """A goal ``PointStamped``: in frame "world", finite and inside ``bounds``."""
    return frame(frame_id, "world") or point("goal", x, y, bounds)


def scan(frame_id: str, robot: str, ranges: np.ndarray, rays: int, scan_time: float) -> str | None:
    """A robot's ``LaserScan``: in the robot's frame, ``rays`` ranges (shape (rays,), m),
    none negative (NaN and +inf are "no return"), a finite ``scan_time`` in [0, 60] s."""
    bad = frame(frame_id, robot)
    if bad is not None:
        return bad
    if ranges.shape != (rays,):
        return f"scan has {ranges.size} ranges, expected {rays}"
    if not 0.0 <= scan_time <= MAX_SCAN_TIME_S:
        return f"scan.scan_time = {scan_time!r} s is not in [0, {MAX_SCAN_TIME_S:g}] s"
    negative = np.flatnonzero(ranges < 0)
    if negative.size:
        j = int(negative[0])
        return f"scan.ranges[{j}] = {float(ranges[j]):g} m is negative ({negative.size} are)"
    return None


def command(
    frame_id: str, robot: str, v: float, omega: float, *, v_max: float, omega_max: float
) -> str | None:
    """A unicycle ``TwistStamped``: in the robot's frame, |v| <= v_max m/s and
    |omega| <= omega_max rad/s (NaN and infinities refused)."""
    bad = frame(frame_id, robot) or finite("twist.linear.x,twist.angular.z", v, omega)
    if bad is not None:
        return bad
    if abs(v) > v_max:
        return f"twist.linear.x = {v:g} m/s is beyond the limit {v_max:g} m/s"
    if abs(omega) > omega_max:
        return f"twist.angular.z = {omega:g} rad/s is beyond the limit {omega_max:g} rad/s"
    return None


def filter_record(
    frame_id: str,
    robot: str,
    k_sts: float,
    u_nom: tuple[float, float],
    u: tuple[float, float],
    *,
    speed_max: float,
    sense: int = 0,
) -> str | None:
    """The bookkeeping fields of a ``FilterRecord``: the robot's frame, no infinite number,
    |u| and |u_nom| at most ``speed_max`` m/s, a circulation ``sense`` of +1, -1 or 0.
    NaN is allowed: a controller records NaN for what it does not report
    (:class:`agents.controller.Command`), and sense 0."""
    bad = frame(frame_id, robot)
    if bad is not None:
        return bad
    if sense not in (-1, 0, 1):
        return f"sense = {sense!r} is not +1 (+pi/2), -1 (-pi/2) or 0 (not reported)"
    values = (
        ("k_sts", k_sts),
        ("u_nom.x", u_nom[0]),
        ("u_nom.y", u_nom[1]),
        ("u.x", u[0]),
        ("u.y", u[1]),
    )
    for name, x in values:
        if math.isinf(x):
            return f"{name} = {x} is infinite (NaN says 'not reported'; inf is no value)"
    for name, (a, b) in (("u_nom", u_nom), ("u", u)):
        if math.hypot(a, b) > speed_max:
            return f"|{name}| = {math.hypot(a, b):g} m/s is beyond {speed_max:g} m/s"
    return None
