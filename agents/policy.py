"""The ce-cbf policy in one place: explicit modes over the hold rule and the standstill rule.

The rules themselves are unchanged: the hold, its sense and its release
(:mod:`agents.direction`), the straight-way test that ends or forbids a hold
(:mod:`agents.line_of_sight`, evaluated by the filter and passed in) and the
standstill coin (:mod:`agents.standstill`). :class:`Policy` owns their state, runs
them in the filter's order and names what the robot is doing and what changed:

========  =================================================================
mode      meaning
========  =================================================================
free      no hold: k_cir from the published formula, the sense from u_nom
hold      a hold (k_cir = 1, sense +pi/2) begun with no stalled hold before
escape    a hold after a stalled hold: the other sense, doubled patience
yield     the standstill coin said yield: held for ``yield_time`` s (the
          hold rule runs with ``may_release=False``: no release while it lasts)
push      the standstill coin said push: no hold for ``yield_time`` s (the
          hold rule runs with ``may_hold=False``: the sense is u_nom's)
========  =================================================================

Transitions (the event recorded on the step it happens):

=================  ==============  ===================================================
from               to              event: when
=================  ==============  ===================================================
free               hold / escape   ``hold``: k_cir_free > 1 - eps_c and the way ahead
                                   is not clear (for ``hold_dwell`` s without a break,
                                   when set; escape: after a stall, ``escapes`` odd
                                   turns the sense round; d0 = d, or with
                                   ``resume_time`` > 0 the last hold's if farther
                                   and it ended by ``clear`` under
                                   ``resume_time`` s ago)
hold / escape      free            ``progress``: d < d0 - min(eps_d, f d0);
                                   ``clear``: the way ahead is free and d <= d0;
                                   ``goal_in_view``: the goal is in sight
hold / escape      escape / free   ``stall``: no new closest approach for
                                   ``stall * 2**escapes`` s; ``retreat``: begun
                                   with d0 < 2 eps_d, d > d0 + ``retreat *
                                   2**escapes``
any                yield / push    ``yield`` / ``push``: still for ``still_time`` s
                                   (a push ends a running hold, and no hold starts
                                   while it lasts; a yield keeps a running hold or
                                   starts one, and none ends while it lasts)
yield / push       by the rules    (none): ``yield_time`` s ran out
=================  ==============  ===================================================

Several events in one step are joined with ``+``. Units: m, m/s, s.
"""

from __future__ import annotations

from typing import NamedTuple

from agents.direction import (
    DEFAULT_CONFIG,
    PolicyConfig,
    PolicyState,
    policy_step,
    retreated,
    yield_or_push,
)
from agents.standstill import NONE, PUSH, YIELD, StandstillState, standstill_step

#: The modes, as recorded.
FREE, HOLD, ESCAPE, YIELDING, PUSHING = "free", "hold", "escape", "yield", "push"
MODES: tuple[str, ...] = (FREE, HOLD, ESCAPE, YIELDING, PUSHING)


class PolicyOutput(NamedTuple):
    """One step's answer: ``k_cir`` to use, circulation ``sign`` (+1: theta_cir = +pi/2,
    -1: -pi/2), the ``mode`` after the step and the ``event`` that changed it ("" if
    none)."""

    k_cir: float
    sign: int
    mode: str
    event: str


class Policy:
    """The state of one robot's ce-cbf policy, stepped once per filter step.

    Args:
        seed: the robot's standstill seed (:func:`agents.standstill.robot_seed`).
        config: the policy's numbers.
    """

    def __init__(self, seed: int, config: PolicyConfig = DEFAULT_CONFIG) -> None:
        self.seed = int(seed)
        self.config = config
        self.reset()

    def reset(self) -> None:
        """No hold, nothing stood still, no coin drawn: a reset policy repeats itself."""
        self.state = PolicyState()
        self.standstill = StandstillState()
        self.mode = FREE

    def step(
        self,
        *,
        k_cir_free: float,
        goal_distance: float,
        unom: tuple[float, float],
        grad: tuple[float, float],
        robot: tuple[float, float],
        dt: float,
        hold_release: float,
        hold_threshold: float,
        goal_in_view: bool,
        way_ahead_clear: bool,
    ) -> PolicyOutput:
        """One step (arguments as :func:`agents.direction.policy_step`; ``robot`` is the
        centre (m), for the standstill rule)."""
        cfg = self.config
        # The standstill rule first: it reads only where the robot is, so the hold rule
        # can know whether this step pushes. A push is "no hold": a running hold ends
        # (the event is ``push``) and none starts, so the sense is mechanism 2's. Before,
        # the hold rule started a hold every pushing step with k_cir_free > 1 - eps_c
        # (a wrong ``hold`` event, d0 moved) and its sense was kept: the sense then
        # alternated with the free one from step to step (room-crowd s0 tb6).
        draws = self.standstill.draws
        self.standstill = standstill_step(
            self.standstill,
            x=robot[0],
            y=robot[1],
            goal_distance=goal_distance,
            dt=dt,
            seed=self.seed,
            still_distance=cfg.still_distance,
            still_time=cfg.still_time,
            yield_time=cfg.yield_time,
            goal_tolerance=cfg.still_goal_tolerance,
        )
        still = self.standstill.mode
        # A yield is "hold for yield_time s": while it lasts the hold rule keeps a running
        # hold (may_release=False). Before, it could release the hold (``clear``: the way
        # ahead free and d <= d0) and yield_or_push started another at once with d0 = d,
        # so the next step released it again: a ``clear`` event every step of the yield
        # (swap4 with Robotarium noise, corridor-headon s0) and d0 never where the yield
        # began.
        before = self.state._replace(hold=False) if still == PUSH else self.state
        state, k_cir = policy_step(
            before,
            k_cir_free=k_cir_free,
            goal_distance=goal_distance,
            unom=unom,
            grad=grad,
            dt=dt,
            hold_release=hold_release,
            hold_threshold=hold_threshold,
            goal_in_view=goal_in_view,
            way_ahead_clear=way_ahead_clear,
            config=cfg,
            may_hold=still != PUSH,
            may_release=still != YIELD,
        )
        events = (
            _hold_events(before, state, goal_distance, hold_release, cfg, goal_in_view)
            if before.hold or state.hold
            else []
        )
        if still:
            state, k_cir = yield_or_push(
                state, k_cir, mode=still, k_cir_free=k_cir_free, goal_distance=goal_distance
            )
            if self.standstill.draws != draws:
                events.append(YIELDING if still == YIELD else PUSHING)
        self.state = state
        self.mode = _mode(state, still)
        return PolicyOutput(k_cir, state.sign, self.mode, "+".join(events) if events else "")

    def elapse(self, dt: float) -> None:
        """A step the filter refused (no usable scan or pose; it commands a stop): its
        ``dt`` s still pass on the policy's clocks, and no rule is applied.

        A running hold's stall clock runs (a hold still ends by a stall ``stall *
        2**escapes`` s after its last closest approach, judged at the next usable step),
        a yield or push runs down and ends when its time is out, and the time since a
        clear-way release grows. The hold dwell's count starts again: its condition has to
        hold without a break, and a refused step does not show it. Where the robot stands
        is not known, so the standstill clock does not move.
        """
        state, still = self.state, self.standstill
        self.state = state._replace(
            stalled=state.stalled + dt if state.hold else state.stalled,
            pending=0.0,
            since_clear=state.since_clear + dt,
        )
        left = max(0.0, still.left - dt)
        self.standstill = still._replace(left=left, mode=still.mode if left > 0.0 else NONE)
        self.mode = _mode(self.state, self.standstill.mode)


def _mode(state: PolicyState, still: int) -> str:
    """The mode named by the hold state and the standstill mode (see the module table)."""
    if still == YIELD:
        return YIELDING
    if still == PUSH:
        return PUSHING
    if state.hold:
        return ESCAPE if state.escapes else HOLD
    return FREE


def _hold_events(
    before: PolicyState,
    after: PolicyState,
    d: float,
    hold_release: float,
    cfg: PolicyConfig,
    goal_in_view: bool,
) -> list[str]:
    """What the hold rule did between ``before`` and ``after`` (see the module table)."""
    events = []
    if before.hold and (not after.hold or after.d0 != before.d0 or after.escapes > before.escapes):
        if goal_in_view:
            events.append("goal_in_view")
        elif after.escapes > before.escapes:
            back = retreated(
                d, before.d0, before.escapes, hold_release=hold_release, retreat=cfg.retreat
            )
            events.append("retreat" if back else "stall")
        elif d < before.d0 - min(hold_release, cfg.release_fraction * before.d0):
            events.append("progress")
        else:
            events.append("clear")
    if after.hold and (not before.hold or events):
        events.append("hold")
    return events
