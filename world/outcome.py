"""The outcome of a run: one definition, used by the world, the in-process runner,
``zencbf report``, the suite and the viewer.

Per robot, from what crossed the wire (poses and filter records) and the physics:

* **reached** / ``t_reach``: its look-ahead point came within the goal tolerance
  (:data:`schemas.robot.GOAL_TOLERANCE`, 0.05 m) of its goal;
* **circulating** (one step): the filter record has ``hold`` or ``k_sts > 0``
  (:func:`is_circulating`); a controller without a circulation row reports
  ``k_sts = NaN`` and never circulates. ``circulation_s`` adds up the steps' periods;
* **stalled** (at one tick): its centre moved less than ``STILL_SPEED * STILL_FOR``
  (5 cm) net over the last :data:`STILL_FOR` (5 s) of simulated time; dithering in
  place counts as standing still. ``deadlock_at`` is the first such tick before it
  reached its goal;
* **failure** of a robot that did not reach its goal (:func:`classify`):
  ``"deadlock"`` when it stands still at the end, ``"livelock"`` when it still moves
  and circulates at the end, ``"deadlock"`` when it stalled at some point before,
  ``"late"`` otherwise (still driving, not circulating, when time ran out);
* **slowdown**: ``sum |u| / sum |u_nom|`` over its filter steps before ``t_reach``;
* **controller_faults**: filter records whose status is one of :data:`FAULT_STATUSES`
  (the agent replaced the controller's answer by a zero command).

A run **succeeds** when every robot reached its goal and there was no contact.
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from typing import Any

import numpy as np

#: a robot away from its goal that moved less than STILL_SPEED * STILL_FOR m (net) in the
#: last STILL_FOR simulated seconds stands still (m/s, s)
STILL_SPEED, STILL_FOR = 0.01, 5.0
#: filter-record statuses of steps whose controller failed (the agent sent zero instead)
FAULT_STATUSES: tuple[str, ...] = ("controller_error", "controller_timeout", "controller_nonfinite")
#: the kinds of failure :func:`classify` returns
FAILURES: tuple[str, ...] = ("deadlock", "livelock", "late")


def is_circulating(hold: bool, k_sts: float) -> bool:
    """Whether one filter step circulates: held, or the circulation row's bound ``k_sts``
    (m/s) is positive. NaN ``k_sts`` (no circulation row) never circulates."""
    return bool(hold) or k_sts > 0.0


def still(moved: float | None) -> bool:
    """Whether a net displacement ``moved`` (m) over :data:`STILL_FOR` s is standing still."""
    return moved is not None and moved < STILL_SPEED * STILL_FOR


def classify(
    *, reached: bool, stalled: bool, moved_last: float | None, circulating_at_end: bool
) -> str | None:
    """How a robot failed: None when it reached its goal, else one of :data:`FAILURES`.

    Args:
        reached: it reached its goal.
        stalled: it stood still (:func:`still`) at some tick before the end, goal not reached.
        moved_last: its net displacement over the last :data:`STILL_FOR` s of the run (m),
            None when the run is shorter.
        circulating_at_end: its last filter step circulated.

    >>> classify(reached=False, stalled=True, moved_last=0.01, circulating_at_end=True)
    'deadlock'
    >>> classify(reached=False, stalled=True, moved_last=0.3, circulating_at_end=True)
    'livelock'
    """
    if reached:
        return None
    if still(moved_last):
        return "deadlock"
    if circulating_at_end:
        return "livelock"
    return "deadlock" if stalled else "late"


def still_mask(moved: np.ndarray) -> np.ndarray:
    """:func:`still` of every element of ``moved`` (m); NaN (unknown) is not still."""
    return np.asarray(moved) < STILL_SPEED * STILL_FOR


class StallWatch:
    """The net displacement of every robot over the last :data:`STILL_FOR` s, per tick.

    Args:
        n: number of robots.
        dt: tick period (s); the window is ``round(STILL_FOR / dt)`` ticks.

    Push every tick's ``(n, 2)`` centres (m), starting with the initial ones; :meth:`moved`
    is then the ``(n,)`` distance (m) between the newest centres and those one window
    before, or None while fewer ticks have been pushed.
    """

    def __init__(self, n: int, dt: float) -> None:
        self.window = max(1, int(round(STILL_FOR / dt)))
        self._ring = np.full((self.window + 1, n, 2), np.nan)
        self.pushed = 0

    def push(self, xy: np.ndarray) -> None:
        """Add the centres ``xy`` (n, 2) of the next tick (m); NaN rows are unknown."""
        self._ring[self.pushed % (self.window + 1)] = xy
        self.pushed += 1

    def moved(self) -> np.ndarray | None:
        """(n,) net displacement (m) over the last window; NaN where a pose is unknown."""
        if self.pushed <= self.window:
            return None
        now = self._ring[(self.pushed - 1) % (self.window + 1)]
        then = self._ring[self.pushed % (self.window + 1)]
        return np.hypot(*(now - then).T)


@dataclass
class RobotBook:
    """What is learnt of one robot beyond physics, from its filter records and the clock.

    Feed every filter record to :meth:`add_record`, and every tick's stall check to
    :meth:`watch`.
    """

    agent_lost: int = 0
    restarts: int = 0
    timeouts: int = 0
    circulation_s: float = 0.0
    variant: str = ""
    bad_messages: dict[str, int] = field(default_factory=dict)  # kind -> inputs dropped
    controller_faults: int = 0
    sum_u: float = 0.0
    sum_u_nom: float = 0.0
    circulating: bool = False
    circulating_t: float = -math.inf
    deadlock_at: float | None = None

    def add_record(
        self,
        *,
        stamp: float,
        variant: str,
        hold: bool,
        k_sts: float,
        speed: float,
        nominal_speed: float,
        status: str,
        period: float,
        reached_at: float | None,
    ) -> None:
        """One filter record answering the observation at ``stamp`` (s).

        ``speed``/``nominal_speed``: |u| and |u_nom| (m/s; NaN when the controller does
        not report them: the step is left out of the slowdown); ``period``: the control
        period (s) the step stands for; ``reached_at``: when the robot reached its goal
        (s), None if not (yet).
        """
        self.variant = variant
        circulating = is_circulating(hold, k_sts)
        if circulating:
            self.circulation_s += period
        if stamp >= self.circulating_t:
            self.circulating, self.circulating_t = circulating, stamp
        if (reached_at is None or stamp < reached_at) and math.isfinite(speed + nominal_speed):
            self.sum_u += speed
            self.sum_u_nom += nominal_speed
        if status in FAULT_STATUSES:
            self.controller_faults += 1

    def watch(self, t: float, moved: float, reached_at: float | None) -> bool:
        """The stall check at tick time ``t`` (s); True when it newly stalled here."""
        if self.deadlock_at is None and reached_at is None and still(float(moved)):
            self.deadlock_at = float(t)
            return True
        return False


def robot_summary(
    name: str,
    book: RobotBook,
    *,
    t_reach: float | None,
    final_distance: float,
    min_clearance: float,
    obstacle_contacts: int,
    robot_contacts: int,
    path_length: float,
    moved_last: float | None,
) -> dict[str, Any]:
    """One robot's entry of a run summary (JSON-ready; see the module docstring)."""
    reached = t_reach is not None
    failure = classify(
        reached=reached,
        stalled=book.deadlock_at is not None,
        moved_last=moved_last,
        circulating_at_end=book.circulating,
    )
    return {
        "name": name,
        "variant": book.variant,
        "reached": reached,
        "t_reach": t_reach,
        "final_distance": final_distance,
        "min_clearance": min_clearance,
        "contacts": obstacle_contacts + robot_contacts,
        "obstacle_contacts": obstacle_contacts,
        "robot_contacts": robot_contacts,
        "path_length": path_length,
        "circulation_s": round(book.circulation_s, 9),
        "agent_lost": book.agent_lost,
        "restarts": book.restarts,
        "timeouts": book.timeouts,
        "slowdown": book.sum_u / book.sum_u_nom if book.sum_u_nom > 0 else None,
        "failure": failure,
        "deadlock": failure == "deadlock",
        "deadlock_at": book.deadlock_at,
        "livelock": failure == "livelock",
        "moved_last_s": moved_last,
        "bad_messages": dict(book.bad_messages),
        "controller_faults": book.controller_faults,
    }


def run_summary(
    *,
    scenario_name: str,
    expect: Any,
    robots: Sequence[Mapping[str, Any]],
    contacts: int,
    sim_s: float,
    ticks: int,
    clock: str,
    wall_s: float,
    loop_s: float,
    latency_s: Sequence[float],
    events: list[dict],
) -> dict[str, Any]:
    """The whole run's summary from its robots' entries (:func:`robot_summary`).

    ``expect``: the scenario's :class:`schemas.scenario.Expect`; ``contacts``: contact
    starts, robot-robot ones counted once per pair;
    ``latency_s``: scan-to-command latencies (s); ``events``: the world's event log.
    """
    robots = [dict(r) for r in robots]
    reached_all = all(r["reached"] for r in robots)
    exp = expect
    violations = exp.violations({r["name"]: r["t_reach"] for r in robots}, contacts)
    variants = sorted({r["variant"] for r in robots if r["variant"]})
    lat = np.asarray(latency_s, dtype=float) * 1e3
    return {
        "scenario": scenario_name,
        "variant": ",".join(variants) if variants else "",
        "clock": clock,
        "success": bool(reached_all and contacts == 0),
        "sim_s": round(sim_s, 9),
        "ticks": ticks,
        "wall_s": wall_s,
        "loop_s": loop_s,
        "realtime_factor": sim_s / loop_s if loop_s > 0 else None,
        "scan_to_command": {
            "samples": int(lat.size),
            "p50_ms": float(np.percentile(lat, 50)) if lat.size else None,
            "p99_ms": float(np.percentile(lat, 99)) if lat.size else None,
        },
        "contacts": contacts,
        "all_reached_at": max((r["t_reach"] for r in robots), default=None)
        if reached_all
        else None,
        "expect": {"reach_all_within": exp.reach_all_within, "max_contacts": exp.max_contacts},
        "expect_ok": not violations,
        "violations": violations,
        "deadlocks": sum(r["deadlock"] for r in robots),
        "livelocks": sum(r["livelock"] for r in robots),
        "controller_faults": sum(r["controller_faults"] for r in robots),
        "robots": robots,
        "events": events,
    }


def sim_robot_summaries(sim: Any, books: Mapping[str, RobotBook], moved_last: Any) -> list[dict]:
    """Every robot's entry from a :class:`world.sim.Sim` and its books, in robot order.

    ``moved_last``: (n,) net displacement over the last window (m), or None.
    """
    goals = sim.goals()
    look = sim.lookahead_points()
    out = []
    for i, (name, s) in enumerate(zip(sim.names, sim.stats(), strict=True)):
        moved = None if moved_last is None or math.isnan(moved_last[i]) else float(moved_last[i])
        out.append(
            robot_summary(
                name,
                books[name],
                t_reach=s.reached_at,
                final_distance=float(np.hypot(*(look[i] - goals[i]))),
                min_clearance=s.min_clearance,
                obstacle_contacts=s.obstacle_contacts,
                robot_contacts=s.robot_contacts,
                path_length=s.path_length,
                moved_last=moved,
            )
        )
    return out
