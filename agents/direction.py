"""The default variant's circulation policy: which way to circulate, and when to stop holding.

The published filter (docs/algorithm.md section 7) always circulates with
``theta_cir = +pi/2`` and ends a hold only on progress (``d < d0 - eps_d``). Run at scale
that leaves robots orbiting forever (docs/filter-history.md: measurements). This module
is the ``ce-cbf`` replacement, as a pure step function on a small immutable state:

* **Direction while not holding.** ``s = +1`` (``theta_cir = +pi/2``) or ``-1``
  (``-pi/2``) by the sign of the nominal input's tangential component
  ``t = u_nom . R(+pi/2) grad_h / |grad_h|``, remade every step, so the circulation row
  never pushes against u_nom. This removes the published filter's undesired
  equilibrium, where k_sts > 0 and u_nom's tangential part opposes the fixed +pi/2
  sense. ``|t| <= tie |u_nom|`` (u_nom straight at the obstacle: a head-on meeting)
  goes to ``+1``, the same for every robot.
  Inside the tie band the sense stays what it was (a Schmitt trigger), so a u_nom
  wavering about the band's edge does not flip it every step.
* **Direction of a hold.** ``+1`` for every robot, as published (measured: picking a
  hold's sense from u_nom makes robots in a swap choose differently and dance around
  each other); after a stalled hold (below) the other sense, alternating.
* **Release.** As published, on progress ``d < d0 - eps_d``; and when the hold has not
  brought the robot ``progress`` m closer to its goal than its closest approach for
  ``stall * 2**escapes`` s: an orbit. The next hold then circulates the other way, with
  a doubled patience (the alternating, doubling search of an unknown boundary: it
  gets around any finite obstacle, and a trap's long escape is not cut short twice).
  Only progress (``d < d0 - min(eps_d, release_fraction d0)``, during the hold or
  after it) resets ``escapes``; a release by a clear way ahead does not.
* **Start.** As published (``k_cir > 1 - eps_c``), but not while the way ahead is clear:
  such a hold would end at the next step by the clear-way release (``d = d0``). With
  ``hold_dwell`` > 0, only once that condition has held ``hold_dwell`` s without a break
  (``PolicyState.pending``); until then the robot is free.

Units: m, m/s, s; ``t`` and ``tie`` are dimensionless.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import NamedTuple

from agents.circulation import _unit


@dataclass(frozen=True)
class PolicyConfig:
    """Numbers of the ce-cbf additions (see the module docstring and docs/filter.md).

    Attributes:
        tie: ``|t| <= tie |u_nom|`` counts as head-on (dimensionless).
        stall: a hold that has not brought the robot ``progress`` m closer to its goal
            than its closest approach for ``stall * 2**escapes`` s ends (s).
        progress: what counts as a new closest approach (m).
        release_fraction: a hold also ends once ``d < (1 - release_fraction) d0``, so
            that holds begun within eps_d of the goal can end by progress too.
        sight_margin: margin (m) added to the robot radius for the straight-way test
            (:func:`agents.line_of_sight.way_is_clear`).
        climb: when no input meets the CBF row, raise h at this fraction of the
            fastest rate the input box allows, as close to u_nom as possible
            (:mod:`agents.filter`, status ``"climb"``).
        still_distance, still_time, yield_time, still_goal_tolerance: the standstill
            rule (:mod:`agents.standstill`): a robot that has not moved
            ``still_distance`` m for ``still_time`` s, farther than
            ``still_goal_tolerance`` m from its goal, yields or pushes for
            ``yield_time`` s, by a coin of its own. ``still_distance`` (0.05 m) is
            above the rocking of a deadlocked robot turning on the spot (its centre
            moves back and forth by 2-3 cm), which restarted the clock at 0.02 m.
        smooth: time constant (s) of the QP's smoothness term: the cost is
            ``|u - u_nom|^2 + (smooth / dt) |u - u_prev|^2`` (:mod:`agents.filter`);
            0 = the published cost. 0.2 s by default, with ``hold_dwell`` (docs/filter.md,
            mechanism 9); from 0.3 s the paper trap deadlocks.
        hold_dwell: a hold starts only once its condition (``k_cir > 1 - eps_c``, the
            way ahead not clear) has held this long (s, the steps' dt added up) without
            a break; 0 = at once, as published. 0.2 s by default, with ``smooth``: together
            they take swap-16 s1 from 13.7 to 8.9 hold switches per robot-minute
            (docs/filter-history.md).
        resume_time: a hold that starts within this long (s) after a hold was ended by
            the clear way ahead resumes that hold's ``d0`` if it was farther from the
            goal (``d0 = max(d, d0_last)``): the two are one encounter. Under an
            angular acceleration limit the robot is still turning the last hold's way
            when the next one starts, so a ``d0`` taken there lies behind where the
            robot will be, and no clear way ends that hold (docs/filter-history.md,
            "the head-on corridor under the Burger limits"). 0 = off (the default: at
            1 s corridor-headon passes under the Burger limits, but the ideal world
            loses corridor-headon s1 and mixed s0).
        retreat: a hold begun near the goal (``d0 < 2 eps_d``, as in mechanism 5) that
            has led the robot more than ``retreat * 2**escapes`` m farther from its goal
            than ``d0`` ends as a stall does (``escapes`` + 1: the next hold turns the
            other way). Near the goal what a hold goes round is a neighbour, often one
            parked at its own goal, and going round it the long way takes the robot
            back; a hold begun farther out (a trap's wall) keeps the stall alone, since
            the way out of a trap can lead far back (docs/filter.md, mechanism 5).
            0.2 m by default; 0 = off.
    """

    tie: float = 0.2
    stall: float = 16.0
    progress: float = 0.05
    release_fraction: float = 0.5
    sight_margin: float = 0.05
    climb: float = 0.25
    still_distance: float = 0.05
    still_time: float = 3.0
    yield_time: float = 3.0
    still_goal_tolerance: float = 0.1
    smooth: float = 0.2
    hold_dwell: float = 0.2
    resume_time: float = 0.0
    retreat: float = 0.2


DEFAULT_CONFIG = PolicyConfig()


class PolicyState(NamedTuple):
    """Hold state of one robot under the ce-cbf policy.

    Attributes:
        hold: circulation forced (k_cir = 1).
        d0: goal distance (m) when the hold began.
        sign: +1 (theta_cir = +pi/2) or -1 (-pi/2) in use.
        best: closest goal distance (m) since the hold began.
        stalled: time (s) since ``best`` last improved by ``progress``.
        escapes: holds ended by a stall since the robot last got eps_d (or
            ``release_fraction d0``) closer to its goal than where a hold began.
        pending: time (s) the hold-start condition has held without a break, while
            not holding (a hold starts once it reaches ``hold_dwell``).
        since_clear: time (s) since a hold was last ended by the clear way ahead
            (inf: none since the last hold of another ending); ``d0`` is that hold's.
    """

    hold: bool = False
    d0: float = math.nan
    sign: int = 1
    best: float = math.nan
    stalled: float = 0.0
    escapes: int = 0
    pending: float = 0.0
    since_clear: float = math.inf


def pick_sign(
    unom_x: float, unom_y: float, grad_x: float, grad_y: float, *, tie: float, current: int = 1
) -> int:
    """+1 or -1: the circulation sense along which the nominal input has a component.

    ``t = u_nom . R(+pi/2) g`` with ``g = grad_h / |grad_h|`` (1/m and m/s in, sign out):
    ``-1`` when ``t < -tie |u_nom|``, ``+1`` when ``t > tie |u_nom|``, and inside the
    tie band (zero vectors included) the ``current`` sense: a Schmitt trigger, so a
    u_nom that wavers about the band's edge does not flip the sense every step. Either
    way u_cir opposes u_nom by at most ``tie |u_nom|``. A robot that has not circulated
    yet has ``current = +1``: a head-on meeting goes to ``+pi/2`` for every such robot.
    """
    g = _unit(grad_x, grad_y)
    if g is None:
        return current
    t = unom_x * -g[1] + unom_y * g[0]
    if abs(t) <= tie * math.hypot(unom_x, unom_y):
        return current
    return 1 if t > 0 else -1


def policy_step(
    state: PolicyState,
    *,
    k_cir_free: float,
    goal_distance: float,
    unom: tuple[float, float],
    grad: tuple[float, float],
    dt: float,
    hold_release: float,
    hold_threshold: float,
    goal_in_view: bool = False,
    way_ahead_clear: bool = False,
    config: PolicyConfig = DEFAULT_CONFIG,
    may_hold: bool = True,
    may_release: bool = True,
) -> tuple[PolicyState, float]:
    """One step of the policy: the new state and the k_cir to use.

    Args:
        state: the state after the previous step.
        k_cir_free: k_cir as the published formula gives it now.
        goal_distance: d = |p - x_goal| (m), robot centre.
        unom, grad: u_nom (m/s) and grad h (1/m) now.
        dt: time since the previous step (s).
        hold_release: eps_d (m); hold_threshold: 1 - eps_c.
        goal_in_view: the goal is within LiDAR range and no return lies on the
            straight way to it (:func:`agents.line_of_sight.way_is_clear`): no hold.
        way_ahead_clear: the part of that way within LiDAR range is free: a hold
            ends if the robot is no farther from its goal than where the hold began.
        config: the policy's numbers.
        may_hold: False while the standstill rule pushes (:mod:`agents.policy`): no
            hold starts, so the sense is mechanism 2's and ``d0`` stays the last
            hold's (the caller ends a running hold by passing it with ``hold=False``).
        may_release: False while the standstill rule yields (:mod:`agents.policy`): a
            running hold is the yield's and lasts as long as the yield does, whatever
            the release rules say (the stall clock still runs, ``d0`` stays); the
            rules apply to it again once the yield is over.
    """
    d = goal_distance
    escapes = state.escapes
    if state.hold and not may_release:
        best, stalled = _closest_approach(state, d, dt, config.progress)
        return PolicyState(True, state.d0, state.sign, best, stalled, escapes), 1.0
    # Real progress: eps_d (or half the way, below 2 eps_d) closer to the goal than where
    # the last hold began. Only that forgets earlier stalls, whether it ends a hold or
    # comes after one; a hold left by a clear way ahead, or by the goal coming into view,
    # keeps the count, so the next hold at the same obstacle still turns the other way.
    progressed = d < state.d0 - min(hold_release, config.release_fraction * state.d0)
    if escapes and not state.hold and progressed:
        escapes = 0
    if goal_in_view:
        picked = pick_sign(unom[0], unom[1], grad[0], grad[1], tie=config.tie, current=state.sign)
        return PolicyState(False, state.d0, picked, escapes=escapes), k_cir_free
    if state.hold:
        d0 = state.d0
        released = progressed or (way_ahead_clear and d <= d0)
        if progressed:
            escapes = 0
        best, stalled = _closest_approach(state, d, dt, config.progress)
        stall_ended = not released and (
            stalled > config.stall * 2.0**escapes
            or retreated(d, d0, escapes, hold_release=hold_release, retreat=config.retreat)
        )
        if stall_ended:
            released = True
            escapes += 1
        if not released:
            return PolicyState(True, d0, state.sign, best, stalled, escapes), 1.0
        # Ended by the clear way ahead (not by progress, not by a stall): a hold that
        # starts again within resume_time s resumes this one's d0.
        since_clear = math.inf if progressed or stall_ended else 0.0
        state = PolicyState(False, d0, state.sign, escapes=escapes, since_clear=since_clear)
    else:
        since_clear = state.since_clear + dt
    pending = 0.0
    if may_hold and k_cir_free > hold_threshold and not way_ahead_clear:
        pending = state.pending + dt
        # Every robot holds with +pi/2 first; after the n-th stalled hold, the other way.
        sign = -1 if escapes % 2 else 1
        if pending >= config.hold_dwell - 1e-9:
            d0 = d
            if since_clear < config.resume_time and state.d0 > d:
                d0 = state.d0
            return PolicyState(True, d0, sign, d, 0.0, escapes), k_cir_free
    picked = pick_sign(unom[0], unom[1], grad[0], grad[1], tie=config.tie, current=state.sign)
    # positional, best and stalled their defaults (NaN, 0): the keyword form costs ~0.15 us
    # more on this, the commonest path (and *unom, *grad in the call above ~0.2 us)
    return PolicyState(
        False, state.d0, picked, math.nan, 0.0, escapes, pending, since_clear
    ), k_cir_free


def way_ahead_matters(
    state: PolicyState, *, k_cir_free: float, goal_distance: float, hold_threshold: float
) -> bool:
    """Whether the answer of :func:`policy_step` from ``state`` can depend on its
    ``way_ahead_clear`` argument.

    It can when a hold could start (``k_cir_free > hold_threshold``: no hold while the
    way ahead is clear) or end by a clear way ahead (a hold, with ``d <= d0``); otherwise
    the answer is the same for either value, and the caller can skip the test
    (:func:`agents.line_of_sight.way_is_clear`, ~6 us: the filter skips 655 of the 820
    tests it ran before in the nonconvex reference replay, none of swap4's).
    ``goal_in_view`` is read whenever it is True.
    """
    return k_cir_free > hold_threshold or (state.hold and goal_distance <= state.d0)


def retreated(d: float, d0: float, escapes: int, *, hold_release: float, retreat: float) -> bool:
    """Whether a hold begun ``d0`` m from the goal has led the robot back to ``d`` m
    from it past its bound: begun near the goal (``d0 < 2 eps_d``, where mechanism 5
    releases halfway) and ``d > d0 + retreat * 2**escapes`` (``retreat`` > 0)."""
    return retreat > 0.0 and d0 < 2.0 * hold_release and d > d0 + retreat * 2.0**escapes


def _closest_approach(
    state: PolicyState, d: float, dt: float, progress: float
) -> tuple[float, float]:
    """A running hold's closest goal distance ``best`` (m) and the time ``stalled`` (s)
    since it last improved by ``progress`` (m), after a step of ``dt`` s at goal distance
    ``d`` (m)."""
    if d < state.best - progress:
        return d, 0.0
    return state.best, state.stalled + dt


def yield_or_push(
    state: PolicyState, k_cir: float, *, mode: int, k_cir_free: float, goal_distance: float
) -> tuple[PolicyState, float]:
    """Apply a standstill mode (:mod:`agents.standstill`) to this step's policy result.

    ``mode`` > 0 (yield): hold (a new hold starts as any other, with +pi/2 unless the
    last stall turned it round) and k_cir = 1. ``mode`` < 0 (push): no hold, k_cir
    from the published formula. 0: ``(state, k_cir)`` unchanged.
    """
    if mode > 0:
        if not state.hold:
            sign = -1 if state.escapes % 2 else 1
            state = state._replace(
                hold=True, d0=goal_distance, best=goal_distance, stalled=0.0, sign=sign
            )
        return state, 1.0
    if mode < 0:
        return state._replace(hold=False), k_cir_free
    return state, k_cir
