"""Python dataclasses for every wire message, one per ``.msg`` file.

Field names and order are exactly those of the ``.msg`` definitions (a test holds
them together). Numeric sequences and fixed arrays are 1-D numpy arrays of the
field's dtype (``float32[]`` -> ``float32``); ``string[]`` is ``list[str]`` and a
sequence of messages is a ``list``. Units are SI (m, rad, s) unless a field says
otherwise. Equality compares arrays element-wise (``np.array_equal``).

``MESSAGE_CLASSES`` maps ``"pkg/msg/Type"`` to its class; each class also carries
its type name as ``__msgtype__``.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass, field, fields
from typing import Any, TypeVar

import numpy as np

#: ``"pkg/msg/Type"`` -> dataclass
MESSAGE_CLASSES: dict[str, type] = {}

_T = TypeVar("_T")


def _message_eq(self: Any, other: object) -> bool:
    if type(other) is not type(self):
        return NotImplemented
    for f in fields(self):
        a, b = getattr(self, f.name), getattr(other, f.name)
        if isinstance(a, np.ndarray) or isinstance(b, np.ndarray):
            if not np.array_equal(a, b):
                return False
        elif a != b:
            return False
    return True


def message(msgtype: str) -> Callable[[type[_T]], type[_T]]:
    """Class decorator: a slotted dataclass registered as wire type ``msgtype``."""

    def wrap(cls: type[_T]) -> type[_T]:
        cls.__msgtype__ = msgtype  # type: ignore[attr-defined]
        cls.__eq__ = _message_eq  # type: ignore[method-assign]
        cls.__hash__ = None  # type: ignore[assignment]  # mutable, compared by value
        new = dataclass(slots=True, eq=False)(cls)
        MESSAGE_CLASSES[msgtype] = new
        return new

    return wrap


def _f32() -> Any:
    return field(default_factory=lambda: np.zeros(0, np.float32))


def _f64(n: int = 0) -> Any:
    return field(default_factory=lambda: np.zeros(n, np.float64))


def _u32() -> Any:
    return field(default_factory=lambda: np.zeros(0, np.uint32))


# --- builtin_interfaces, std_msgs, rosgraph_msgs ------------------------------------------


@message("builtin_interfaces/msg/Time")
class Time:
    """A time stamp: ``sec`` (int32, s) + ``nanosec`` (uint32, 0 <= ns < 1e9)."""

    sec: int = 0
    nanosec: int = 0

    @classmethod
    def from_sec(cls, t: float) -> Time:
        """The stamp nearest to ``t`` seconds (floor seconds, rounded nanoseconds)."""
        if not math.isfinite(t):
            raise ValueError(f"cannot make a Time from {t!r}: the time must be finite")
        sec = math.floor(t)
        nanosec = round((t - sec) * 1e9)
        if nanosec >= 1_000_000_000:
            sec, nanosec = sec + 1, nanosec - 1_000_000_000
        return cls(int(sec), int(nanosec))

    def to_sec(self) -> float:
        """The stamp in seconds (float)."""
        return self.sec + self.nanosec * 1e-9


@message("std_msgs/msg/Header")
class Header:
    """Stamp and coordinate frame (zencbf: ``"world"``, or a robot name)."""

    stamp: Time = field(default_factory=Time)
    frame_id: str = ""


@message("rosgraph_msgs/msg/Clock")
class Clock:
    """Simulation time, published by the world process."""

    clock: Time = field(default_factory=Time)


# --- geometry_msgs -------------------------------------------------------------------------


@message("geometry_msgs/msg/Point")
class Point:
    """A position (m)."""

    x: float = 0.0
    y: float = 0.0
    z: float = 0.0


@message("geometry_msgs/msg/Vector3")
class Vector3:
    """A free vector (units of the field that holds it)."""

    x: float = 0.0
    y: float = 0.0
    z: float = 0.0


@message("geometry_msgs/msg/Quaternion")
class Quaternion:
    """An orientation as a unit quaternion (x, y, z, w); the default is the identity."""

    x: float = 0.0
    y: float = 0.0
    z: float = 0.0
    w: float = 1.0


@message("geometry_msgs/msg/Pose")
class Pose:
    """Position (m) and orientation."""

    position: Point = field(default_factory=Point)
    orientation: Quaternion = field(default_factory=Quaternion)


@message("geometry_msgs/msg/PoseStamped")
class PoseStamped:
    """A pose in ``header.frame_id`` at ``header.stamp``."""

    header: Header = field(default_factory=Header)
    pose: Pose = field(default_factory=Pose)


@message("geometry_msgs/msg/PointStamped")
class PointStamped:
    """A point (m) in ``header.frame_id`` at ``header.stamp``."""

    header: Header = field(default_factory=Header)
    point: Point = field(default_factory=Point)


@message("geometry_msgs/msg/Twist")
class Twist:
    """Velocity: ``linear`` (m/s) and ``angular`` (rad/s)."""

    linear: Vector3 = field(default_factory=Vector3)
    angular: Vector3 = field(default_factory=Vector3)


@message("geometry_msgs/msg/TwistStamped")
class TwistStamped:
    """A velocity command in ``header.frame_id`` (zencbf: the robot's body frame)."""

    header: Header = field(default_factory=Header)
    twist: Twist = field(default_factory=Twist)


@message("geometry_msgs/msg/Transform")
class Transform:
    """A rigid transform: ``translation`` (m) and ``rotation``."""

    translation: Vector3 = field(default_factory=Vector3)
    rotation: Quaternion = field(default_factory=Quaternion)


@message("geometry_msgs/msg/TransformStamped")
class TransformStamped:
    """The pose of ``child_frame_id`` in ``header.frame_id``."""

    header: Header = field(default_factory=Header)
    child_frame_id: str = ""
    transform: Transform = field(default_factory=Transform)


@message("tf2_msgs/msg/TFMessage")
class TFMessage:
    """A batch of transforms."""

    transforms: list[TransformStamped] = field(default_factory=list)


# --- sensor_msgs ---------------------------------------------------------------------------


@message("sensor_msgs/msg/LaserScan")
class LaserScan:
    """One planar LiDAR sweep.

    Angles in rad (counter-clockwise, in ``header.frame_id``), times in s, ranges in m.
    ``ranges`` and ``intensities`` are float32 arrays of shape (n_rays,) (intensities
    may be empty).
    """

    header: Header = field(default_factory=Header)
    angle_min: float = 0.0
    angle_max: float = 0.0
    angle_increment: float = 0.0
    time_increment: float = 0.0
    scan_time: float = 0.0
    range_min: float = 0.0
    range_max: float = 0.0
    ranges: np.ndarray = _f32()
    intensities: np.ndarray = _f32()


# --- zencbf_msgs ---------------------------------------------------------------------------


@message("zencbf_msgs/msg/FilterRecord")
class FilterRecord:
    """What one robot's filter saw and answered in one step.

    ``header.stamp`` is the stamp of the observation answered, ``header.frame_id`` the
    robot name. ``grad_h``, ``u_nom``, ``u``: float64 arrays of shape (2,), world frame
    (``u_nom``, ``u`` in m/s). ``v`` m/s, ``omega`` rad/s. ``points``: float32 array of
    shape (2 * n_points,), x0, y0, x1, y1, ... in the world frame (m).
    ``solve_time_us`` in microseconds. ``mode``: the controller's mode after the step
    (ce-cbf: free, hold, escape, yield, push), empty when it reports none; ``sense``: the
    circulation sense in use, +1 (theta_cir = +pi/2), -1 (-pi/2) or 0 (not reported);
    ``event``: what changed the mode in this step (e.g. ``"stall+hold"``), else empty.
    """

    header: Header = field(default_factory=Header)
    seq: int = 0
    variant: str = ""
    h: float = 0.0
    grad_h: np.ndarray = _f64(2)
    k_cir: float = 0.0
    k_sts: float = 0.0
    hold: bool = False
    u_nom: np.ndarray = _f64(2)
    u: np.ndarray = _f64(2)
    v: float = 0.0
    omega: float = 0.0
    n_points: int = 0
    points: np.ndarray = _f32()
    status: str = ""
    reason: str = ""
    solve_time_us: float = 0.0
    mode: str = ""
    sense: int = 0
    event: str = ""


@message("zencbf_msgs/msg/WorldEvent")
class WorldEvent:
    """Something the world saw happen (``kind``: contact_start, contact_end, goal_reached,
    agent_joined, agent_lost, run_started, run_finished, bad_command, ...), at (x, y) m."""

    header: Header = field(default_factory=Header)
    seq: int = 0
    kind: str = ""
    robot: str = ""
    other: str = ""
    x: float = 0.0
    y: float = 0.0
    detail: str = ""


@message("zencbf_msgs/msg/StaticMap")
class StaticMap:
    """The static scene of a run.

    Flattened float64 arrays (m): ``segments`` (4 per edge: x0, y0, x1, y1, every
    obstacle edge incl. polygon edges), ``circles`` (3 each: cx, cy, r),
    ``polygon_points`` (2 per vertex, polygon after polygon; ``polygon_sizes`` uint32
    vertex counts), ``robot_goals`` (2 per robot, in ``robot_names`` order).
    """

    header: Header = field(default_factory=Header)
    scenario: str = ""
    scenario_toml: str = ""
    segments: np.ndarray = _f64()
    circles: np.ndarray = _f64()
    polygon_sizes: np.ndarray = _u32()
    polygon_points: np.ndarray = _f64()
    robot_names: list[str] = field(default_factory=list)
    robot_goals: np.ndarray = _f64()
    robot_radius: float = 0.0


# --- the poses real robots publish (see schemas.ros2.interfaces) ---------------------------


@message("geometry_msgs/msg/Pose2D")
class Pose2D:
    """A planar pose: ``x``, ``y`` (m) and heading ``theta`` (rad); no stamp, no frame."""

    x: float = 0.0
    y: float = 0.0
    theta: float = 0.0


@message("geometry_msgs/msg/PoseWithCovariance")
class PoseWithCovariance:
    """A pose and its 6x6 covariance, row-major float64 (36,) (x, y, z, rot x, y, z)."""

    pose: Pose = field(default_factory=Pose)
    covariance: np.ndarray = _f64(36)


@message("geometry_msgs/msg/TwistWithCovariance")
class TwistWithCovariance:
    """A velocity and its 6x6 covariance, row-major float64 (36,)."""

    twist: Twist = field(default_factory=Twist)
    covariance: np.ndarray = _f64(36)


@message("nav_msgs/msg/Odometry")
class Odometry:
    """A robot's pose in ``header.frame_id`` and its velocity in ``child_frame_id``."""

    header: Header = field(default_factory=Header)
    child_frame_id: str = ""
    pose: PoseWithCovariance = field(default_factory=PoseWithCovariance)
    twist: TwistWithCovariance = field(default_factory=TwistWithCovariance)
