"""Short constructors and readers for the messages zencbf sends.

Stamps are float seconds (simulation time), positions m, angles rad (yaw about
+z, counter-clockwise), speeds m/s and rad/s. The robot is planar: z = 0, and
orientations are pure yaw.
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np

from schemas.messages import (
    Clock,
    Header,
    LaserScan,
    Point,
    PointStamped,
    Pose,
    PoseStamped,
    Quaternion,
    Time,
    Transform,
    TransformStamped,
    Twist,
    TwistStamped,
    Vector3,
)


def header(stamp_s: float, frame_id: str) -> Header:
    """A header stamped ``stamp_s`` seconds in ``frame_id``."""
    return Header(Time.from_sec(stamp_s), frame_id)


def stamp_of(msg: Any) -> float:
    """The stamp of a message with a header (or of a ``Clock``), in seconds."""
    if isinstance(msg, Clock):
        return msg.clock.to_sec()
    return msg.header.stamp.to_sec()


def quaternion_from_yaw(theta: float) -> Quaternion:
    """The rotation by ``theta`` rad about +z."""
    return Quaternion(0.0, 0.0, math.sin(0.5 * theta), math.cos(0.5 * theta))


def yaw_of(msg: PoseStamped | Pose | TransformStamped | Transform | Quaternion) -> float:
    """Yaw in rad, in (-pi, pi], of a pose, transform or quaternion."""
    if isinstance(msg, PoseStamped):
        msg = msg.pose
    if isinstance(msg, TransformStamped):
        msg = msg.transform
    if isinstance(msg, Pose):
        q = msg.orientation
    elif isinstance(msg, Transform):
        q = msg.rotation
    else:
        q = msg
    return yaw_from_quaternion(q.x, q.y, q.z, q.w)


def yaw_from_quaternion(x: float, y: float, z: float, w: float) -> float:
    """Yaw in rad, in (-pi, pi], of the unit quaternion ``(x, y, z, w)``."""
    return math.atan2(2.0 * (w * z + x * y), 1.0 - 2.0 * (y * y + z * z))


def pose_msg(stamp_s: float, frame: str, x: float, y: float, theta: float) -> PoseStamped:
    """A planar pose: position (x, y) m and heading ``theta`` rad, in ``frame``."""
    return PoseStamped(
        header(stamp_s, frame),
        Pose(Point(float(x), float(y), 0.0), quaternion_from_yaw(float(theta))),
    )


def pose_xy_yaw(msg: PoseStamped) -> tuple[float, float, float]:
    """``(x, y, theta)`` of a planar pose (m, m, rad)."""
    p = msg.pose.position
    return p.x, p.y, yaw_of(msg)


def point_msg(stamp_s: float, frame: str, x: float, y: float) -> PointStamped:
    """A planar point (x, y) m in ``frame`` (e.g. a goal)."""
    return PointStamped(header(stamp_s, frame), Point(float(x), float(y), 0.0))


def point_xy(msg: PointStamped) -> tuple[float, float]:
    """``(x, y)`` of a stamped point (m)."""
    return msg.point.x, msg.point.y


def twist_msg(stamp_s: float, frame: str, v: float, omega: float) -> TwistStamped:
    """A unicycle command: forward speed ``v`` m/s along body +x, turn rate ``omega`` rad/s."""
    return TwistStamped(
        header(stamp_s, frame),
        Twist(Vector3(float(v), 0.0, 0.0), Vector3(0.0, 0.0, float(omega))),
    )


def twist_v_omega(msg: TwistStamped) -> tuple[float, float]:
    """``(v, omega)`` of a unicycle command (m/s, rad/s)."""
    return msg.twist.linear.x, msg.twist.angular.z


def clock_msg(t: float) -> Clock:
    """The simulation clock at ``t`` seconds."""
    return Clock(Time.from_sec(t))


def transform_msg(
    stamp_s: float, parent: str, child: str, x: float, y: float, theta: float
) -> TransformStamped:
    """The planar pose (x, y m, theta rad) of frame ``child`` in frame ``parent``."""
    return TransformStamped(
        header(stamp_s, parent),
        child,
        Transform(Vector3(float(x), float(y), 0.0), quaternion_from_yaw(float(theta))),
    )


def scan_msg(
    stamp_s: float,
    frame: str,
    ranges: Any,
    *,
    angle_min: float,
    angle_increment: float,
    range_min: float,
    range_max: float,
    scan_time: float = 0.0,
    time_increment: float = 0.0,
    intensities: Any = None,
) -> LaserScan:
    """A LaserScan of ``ranges`` (shape (n_rays,), m; cast to float32).

    Ray j points at ``angle_min + j * angle_increment`` rad in ``frame``;
    ``angle_max`` is the angle of the last ray.
    """
    r = np.asarray(ranges, dtype=np.float32)
    if r.ndim != 1:
        raise ValueError(f"ranges must have shape (n_rays,), got {r.shape}")
    inten = np.zeros(0, np.float32) if intensities is None else np.asarray(intensities, np.float32)
    return LaserScan(
        header(stamp_s, frame),
        angle_min=float(angle_min),
        angle_max=float(angle_min + max(r.shape[0] - 1, 0) * angle_increment),
        angle_increment=float(angle_increment),
        time_increment=float(time_increment),
        scan_time=float(scan_time),
        range_min=float(range_min),
        range_max=float(range_max),
        ranges=r,
        intensities=inten,
    )
