"""The default variant's circulation policy: which way to circulate, and when to stop holding.

The published filter (ALGORITHM.md section 5) always circulates with
``theta_cir = +pi/2`` and ends a hold only on progress (``d < d0 - eps_d``). Run at scale
that leaves robots orbiting forever (docs/filter.md has the measurements). This module
is the ``ce-cbf`` replacement, as a pure step function on a small immutable state:

* **Direction.** ``s = +1`` (``theta_cir = +pi/2``) or ``-1`` (``-pi/2``), chosen by the
  sign of the nominal input's tangential component ``t = u_nom . R(+pi/2) grad_h / |.|``
  so that u_cir never opposes u_nom when the choice is made. When ``|t|`` is below
  ``tie * |u_nom|`` (the nominal input points straight at the obstacle: a head-on meeting)
  the tie goes to ``+1``, "keep the obstacle on the left", the same rule for every robot.
  While not holding the choice is remade each step; a hold keeps the one made when it
  began (in a trap, flipping would undo the escape).
* **Release.** As published, on progress ``d < d0 - eps_d``; and when the goal is in
  sight (within LiDAR range with no return near the straight way to it: no obstacle is
  left to get around); and after ``stall`` s without a new closest approach to the goal
  (an orbit), when the hold ends and the next one picks its direction afresh.

Units: m, m/s, s; ``t`` and ``tie`` are dimensionless.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import NamedTuple

import numpy as np

from agents.circulation import _unit


@dataclass(frozen=True)
class PolicyConfig:
    """Knobs of the ce-cbf circulation policy (see the module docstring)."""

    tie: float = 0.2
    stall: float = math.inf
    sight_width: float = 0.15
    progress: float = 0.05
    keep_sign: bool = True
    sight: bool = False
    pick_free: bool = True
    pick_hold: bool = False
    min_extent: float = 0.0
    gap: float = 0.1


DEFAULT_CONFIG = PolicyConfig()


class PolicyState(NamedTuple):
    """Hold state of one robot under the ce-cbf policy.

    Attributes:
        hold: circulation forced (k_cir = 1).
        d0: goal distance (m) when the hold began.
        sign: +1 (theta_cir = +pi/2) or -1 (-pi/2) in use.
        best: closest goal distance (m) since the hold began.
        stalled: time (s) since ``best`` last improved by ``progress``.
    """

    hold: bool = False
    d0: float = math.nan
    sign: int = 1
    best: float = math.nan
    stalled: float = 0.0


def pick_sign(unom_x: float, unom_y: float, grad_x: float, grad_y: float, *, tie: float) -> int:
    """+1 or -1: the circulation sense along which the nominal input has a component.

    ``t = u_nom . R(+pi/2) g`` with ``g = grad_h / |grad_h|``; ``+1`` when
    ``t >= -tie |u_nom|`` (ties and zero vectors included), ``-1`` otherwise... with the
    tie band symmetric: ``|t| <= tie |u_nom|`` gives ``+1``.
    """
    g = _unit(grad_x, grad_y)
    if g is None:
        return 1
    t = unom_x * -g[1] + unom_y * g[0]
    if abs(t) <= tie * math.hypot(unom_x, unom_y):
        return 1
    return 1 if t > 0 else -1


def goal_in_sight(
    points: np.ndarray,
    goal_x: float,
    goal_y: float,
    *,
    max_range: float,
    half_width: float,
) -> bool:
    """Whether the straight way from the scan origin to the goal is seen free.

    Args:
        points: (N, 2) LiDAR returns relative to the scan origin (m).
        goal_x, goal_y: the goal relative to the scan origin (m).
        max_range: LiDAR range (m): a goal farther than ``max_range - half_width`` is
            not in sight (what lies before it is not all seen).
        half_width: no return may lie within this distance (m) of the segment.
    """
    d = math.hypot(goal_x, goal_y)
    if d > max_range - half_width:
        return False
    if len(points) == 0:
        return True
    if d == 0.0:
        dist = np.hypot(points[:, 0], points[:, 1])
    else:
        ux, uy = goal_x / d, goal_y / d
        along = np.clip(points[:, 0] * ux + points[:, 1] * uy, 0.0, d)
        dist = np.hypot(points[:, 0] - along * ux, points[:, 1] - along * uy)
    return bool(dist.min() > half_width)


def nearest_obstacle_extent(
    rays: np.ndarray, ranges: np.ndarray, directions: np.ndarray, *, n_rays: int, gap: float
) -> float:
    """Size (m) of the obstacle the nearest return belongs to, as the scan shows it.

    The returns are split into obstacles where two neighbouring rays are not both
    returns or their points are more than ``gap`` m apart (circularly: ray
    ``n_rays - 1`` neighbours ray 0). The result is the largest distance from the
    nearest return to a return of its obstacle: at most the diameter of a convex
    obstacle (0.2 m for a robot), large for a wall.

    Args:
        rays: (M,) increasing ray indices of the returns (M >= 1).
        ranges: (M,) their ranges (m).
        directions: (M,) complex unit directions of those rays (world orientation).
        n_rays: rays per scan.
        gap: largest distance (m) between neighbouring points of one obstacle.
    """
    z = directions * ranges
    m = len(z)
    k = int(np.argmin(ranges))
    if m == 1:
        return 0.0
    breaks = (np.diff(rays) != 1) | (np.abs(np.diff(z)) > gap)
    label = np.concatenate(([0], np.cumsum(breaks)))
    members = label == label[k]
    if rays[0] == 0 and rays[-1] == n_rays - 1 and abs(z[0] - z[-1]) <= gap:
        if label[k] in (label[0], label[-1]):
            members |= (label == label[0]) | (label == label[-1])
    return float(np.abs(z[members] - z[k]).max())


def policy_step(
    state: PolicyState,
    *,
    k_cir_free: float,
    goal_distance: float,
    unom: tuple[float, float],
    grad: tuple[float, float],
    in_sight: bool,
    extent: float = math.inf,
    dt: float,
    hold_release: float,
    hold_threshold: float,
    config: PolicyConfig = DEFAULT_CONFIG,
) -> tuple[PolicyState, float]:
    """One step of the policy: the new state and the k_cir to use.

    Args:
        state: the state after the previous step.
        k_cir_free: k_cir as the published formula gives it now.
        goal_distance: d = |p - x_goal| (m), robot centre.
        unom, grad: u_nom (m/s) and grad h (1/m) now.
        in_sight: :func:`goal_in_sight` for this scan.
        dt: time since the previous step (s).
        hold_release: eps_d (m); hold_threshold: 1 - eps_c.
    """
    d = goal_distance
    if state.hold:
        released = d < state.d0 - hold_release or (config.sight and in_sight)
        best, stalled = state.best, state.stalled + dt
        if d < best - config.progress:
            best, stalled = d, 0.0
        if stalled > config.stall:
            released = True
        if not released:
            sign = state.sign if config.keep_sign else pick_sign(*unom, *grad, tie=config.tie)
            return PolicyState(True, state.d0, sign, best, stalled), 1.0
        state = PolicyState(False, state.d0, state.sign)
    picked = pick_sign(*unom, *grad, tie=config.tie)
    if (
        k_cir_free > hold_threshold
        and not (config.sight and in_sight)
        and extent > config.min_extent
    ):
        return PolicyState(True, d, picked if config.pick_hold else 1, d, 0.0), k_cir_free
    return PolicyState(False, state.d0, picked if config.pick_free else 1), k_cir_free
