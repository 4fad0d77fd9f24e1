"""The controller API: what a robot's safety filter (or any controller) sees and answers.

A controller is any object with two methods (:class:`Controller`)::

    reset(self, *, seed: int) -> None
    step(self, obs: Observation) -> Command

One instance drives one robot. The agent process builds it once from keyword parameters
(a scenario's ``[filter]`` table, the robot's own ``filter`` table and ``--set k=v``),
calls ``reset(seed=...)`` before the first step (and again when a new run starts), then
``step`` once per observation. The in-process runner (:mod:`tools.launch.local`) calls it the
same way. Select a controller anywhere a variant name is accepted: a built-in name
(``ce-cbf``), ``module.path:ClassName`` on the Python path, or a name registered in the
``zencbf.controllers`` entry-point group (:mod:`agents.registry`).

A complete controller, a proportional go-to-goal law with no safety at all:

>>> import math
>>> class GoToGoal:
...     def __init__(self, *, gain: float = 1.0) -> None:
...         self.gain = gain
...     def reset(self, *, seed: int) -> None:
...         pass
...     def step(self, obs: Observation) -> Command:
...         x, y, theta = obs.pose
...         bearing = math.atan2(obs.goal[1] - y, obs.goal[0] - x) - theta
...         return Command(v=0.1, omega=self.gain * math.remainder(bearing, math.tau))
>>> obs = Observation.example()
>>> GoToGoal(gain=2.0).step(obs).omega
0.0

Units: m, s, rad, m/s, rad/s; angles in the robot frame unless said otherwise.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass, field
from typing import Any, Protocol, runtime_checkable

import numpy as np

_NAN = math.nan


@dataclass(frozen=True)
class Observation:
    """What one robot knows at one control step.

    Attributes:
        stamp: time of the observation (s): the pose's stamp, simulated time in lockstep.
        dt: time since the previous step (s), from the stamps; 0.0 on the first step
            after a reset.
        pose: robot centre and heading ``(x m, y m, theta rad)`` at ``stamp``, world frame.
        goal: ``(gx, gy)`` (m), world frame.
        ranges: ``(rays,)`` float32 LiDAR ranges (m); ``inf``, NaN, or a value at or
            beyond ``range_max`` means no return on that ray.
        angles: ``(rays,)`` ray angles (rad) in the frame of the pose the scan was
            taken from (``scan_pose``), counter-clockwise from the heading.
        range_max: LiDAR range (m).
        robot_radius: radius of the robot's body (m).
        scan_pose: pose ``(x, y, theta)`` the scan was taken from; equal to ``pose``
            unless the LiDAR is delayed (``[lidar] delay``).
        scan_stamp: capture time of the scan (s).
    """

    stamp: float
    dt: float
    pose: tuple[float, float, float]
    goal: tuple[float, float]
    ranges: np.ndarray
    angles: np.ndarray
    range_max: float
    robot_radius: float
    scan_pose: tuple[float, float, float] | None = None
    scan_stamp: float | None = None

    @property
    def origin(self) -> tuple[float, float, float]:
        """The pose the scan was taken from (``scan_pose``, else ``pose``)."""
        return self.pose if self.scan_pose is None else self.scan_pose

    def returns(self) -> np.ndarray:
        """``(k, 2)`` world-frame points (m) of the rays that hit something."""
        r = np.asarray(self.ranges, dtype=float)
        hit = np.isfinite(r) & (r < self.range_max) & (r >= 0.0)
        x, y, theta = self.origin
        a = self.angles[hit] + theta
        return np.column_stack((x + r[hit] * np.cos(a), y + r[hit] * np.sin(a)))

    @classmethod
    def example(cls, *, rays: int = 360, range_max: float = 0.5) -> Observation:
        """A robot at the origin facing +x, goal 1 m ahead, nothing in range (for docs/tests)."""
        return cls(
            stamp=0.0,
            dt=0.0,
            pose=(0.0, 0.0, 0.0),
            goal=(1.0, 0.0),
            ranges=np.full(rays, np.inf, dtype=np.float32),
            angles=ray_angles(rays),
            range_max=range_max,
            robot_radius=0.1,
        )


def ray_angles(rays: int) -> np.ndarray:
    """``(rays,)`` angles (rad) of a full-turn LiDAR: ray j at ``j * 2 pi / rays``."""
    if not isinstance(rays, int) or rays < 1:
        raise ValueError(f"rays must be a whole number >= 1, got {rays!r}")
    return np.arange(rays) * (2.0 * math.pi / rays)


@dataclass(eq=False)
class Command:
    """A controller's answer: the unicycle command, and what it wants recorded.

    Only ``v`` and ``omega`` are required. The diagnostics fill the robot's
    ``zencbf_msgs/FilterRecord`` (recorded, plotted, shown in the viewer); leave out what
    a controller does not have (NaN, or empty, is recorded).

    Attributes:
        v: forward speed (m/s).
        omega: turn rate (rad/s), counter-clockwise.
        h: safety value at the controlled point (dimensionless; >= 0 safe).
        grad_h: ``(2,)`` gradient of h, world frame (1/m).
        k_cir: circulation coefficient in [-1, 1].
        k_sts: bound of the circulation row the QP enforced (m/s); NaN when the
            controller has no circulation row. A step *circulates* when ``hold`` or
            ``k_sts > 0`` (:func:`world.outcome.is_circulating`).
        hold: the circulation is held.
        u: ``(2,)`` rectified single-integrator input, world frame (m/s).
        u_nom: ``(2,)`` nominal single-integrator input, world frame (m/s).
        points: ``(k, 2)`` points the controller used (e.g. GP training points), world frame (m).
        status: one word for the step, e.g. ``"solved"``; ``"controller_error"``,
            ``"controller_timeout"`` and ``"controller_nonfinite"`` are the agent's own.
        reason: why the step fell back, empty when normal.
        mode: the controller's mode after the step, e.g. ``ce-cbf``'s ``"hold"``
            (:mod:`agents.policy`); empty when it has none. The viewer colours robots by
            it; the log counts its switches.
        sense: the circulation sense in use: +1 (theta_cir = +pi/2), -1 (-pi/2); 0 when
            not reported (anything else is recorded as 0).
        event: what changed the mode in this step (e.g. ``"stall+hold"``), else empty.
    """

    v: float
    omega: float
    h: float = _NAN
    grad_h: Sequence[float] | np.ndarray = (_NAN, _NAN)
    k_cir: float = _NAN
    k_sts: float = _NAN
    hold: bool = False
    u: Sequence[float] | np.ndarray = (_NAN, _NAN)
    u_nom: Sequence[float] | np.ndarray = (_NAN, _NAN)
    points: np.ndarray = field(default_factory=lambda: np.zeros((0, 2)))
    status: str = "ok"
    reason: str = ""
    mode: str = ""
    sense: int = 0
    event: str = ""

    def is_finite(self) -> bool:
        """Whether ``v`` and ``omega`` are finite real numbers."""
        try:
            return math.isfinite(float(self.v)) and math.isfinite(float(self.omega))
        except (TypeError, ValueError):
            return False


def real(x: Any) -> float:
    """A diagnostic number as a float; NaN when it is absent or not a number."""
    try:
        return float(x)
    except (TypeError, ValueError):
        return math.nan


def pair(xy: Any) -> np.ndarray:
    """A diagnostic vector as a ``(2,)`` float array; NaNs when absent or malformed."""
    try:
        return np.asarray(xy, dtype=np.float64).reshape(2)
    except (TypeError, ValueError):
        return np.full(2, np.nan)


def label(text: Any) -> str:
    """A diagnostic word (``mode``, ``event``) as a string: empty when absent (None), NUL
    characters dropped (a CDR string cannot hold them)."""
    return "" if text is None else str(text).replace("\0", "")


def sense(x: Any) -> int:
    """A circulation sense as recorded: +1 or -1 when ``x`` is one of them, else 0 (not
    reported)."""
    try:
        return int(x) if x in (1, -1) else 0
    except (TypeError, ValueError):
        return 0


@runtime_checkable
class Controller(Protocol):
    """One robot's controller (see the module docstring for an example)."""

    def reset(self, *, seed: int) -> None:
        """Forget everything of the previous run; ``seed`` is this robot's own (int >= 0)."""

    def step(self, obs: Observation) -> Command:
        """The command answering ``obs``."""


class ControllerError(ValueError):
    """A controller cannot be found or built; the message says which and how to fix it."""
