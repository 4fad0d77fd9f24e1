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
  (the agent replaced the controller's answer by a zero command);
* **smoothness** (:class:`Smoothness`, :func:`smoothness`), while driving to the goal
  (ticks before ``t_reach``): from the command ``(v, omega)`` the world applied at
  every tick (a robot starts at rest; a tick without a command counts as zero, as the
  world sends zero), the mean ``|dv|`` and ``|d omega|`` between consecutive ticks
  (per step and per second) and the RMS jerk ``d^2 v / dt^2`` (m/s^3; angular:
  rad/s^3); from the filter records, the **switches** per robot-minute of ``hold`` and
  of ``mode`` (:meth:`Smoothness.add_record`): a switch is a counted record whose value
  differs from the previous counted record's; a record counts when it answers an
  observation before ``t_reach`` and is newer than the last one counted (one arriving
  late is left out). Records without a mode (empty: the controller reports none) are
  left out of the mode switches and of the minutes they are divided by.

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
class Smoothness:
    """Running sums of one robot's command changes and hold switches (see
    :func:`smoothness` for the figures). Fed by :meth:`RobotBook.add_command` and
    :meth:`RobotBook.add_record`."""

    steps: int = 0  #: commands counted
    seconds: float = 0.0  #: their periods added up (s)
    sum_dv: float = 0.0  #: sum |v_k - v_{k-1}| (m/s)
    sum_dw: float = 0.0  #: sum |omega_k - omega_{k-1}| (rad/s)
    sum_jerk2: float = 0.0  #: sum (d^2 v / dt^2)^2 ((m/s^3)^2)
    sum_ajerk2: float = 0.0  #: sum (d^2 omega / dt^2)^2 ((rad/s^3)^2)
    prev: tuple[float, float] = (0.0, 0.0)  #: last command (v, omega); at rest before the first
    prev_acc: tuple[float, float] = (0.0, 0.0)  #: last (dv/dt, d omega/dt)
    record_s: float = 0.0  #: periods of the filter records counted, added up (s)
    hold_switches: int = 0  #: records whose hold differs from the one before
    hold: bool | None = None  #: the last record's hold (None before the first)
    record_t: float = -math.inf  #: the last counted record's stamp (s)
    mode_s: float = 0.0  #: periods of the counted records that report a mode (s)
    mode_switches: int = 0  #: records whose mode differs from the previous mode reported
    mode: str = ""  #: the last mode reported ("" before the first)

    def add_record(
        self, *, stamp: float, hold: bool, mode: str, period: float, reached_at: float | None
    ) -> None:
        """Count one filter record's ``hold`` and ``mode`` (``""``: not reported) switches:
        the record answers the observation at ``stamp`` (s) and stands for ``period`` s;
        only records before ``reached_at`` (s) and newer than the last counted count."""
        if (reached_at is not None and stamp >= reached_at) or stamp <= self.record_t:
            return
        self.hold_switches += self.hold is not None and bool(hold) != self.hold
        self.hold, self.record_t = bool(hold), stamp
        self.record_s += period
        if mode:
            self.mode_switches += bool(self.mode) and mode != self.mode
            self.mode = mode
            self.mode_s += period

    @classmethod
    def from_figures(cls, figures: Mapping[str, Any]) -> Smoothness:
        """The sums back from one entry of :func:`smoothness` (to pool several)."""
        steps = int(figures.get("steps") or 0)

        def total(key: str, power: int = 1) -> float:
            x = figures.get(key)
            return 0.0 if x is None else float(x) ** power * steps

        return cls(
            steps=steps,
            seconds=float(figures.get("command_s") or 0.0),
            sum_dv=total("dv_per_step"),
            sum_dw=total("domega_per_step"),
            sum_jerk2=total("jerk_rms", 2),
            sum_ajerk2=total("angular_jerk_rms", 2),
            record_s=float(figures.get("record_s") or 0.0),
            hold_switches=int(figures.get("hold_switches") or 0),
            mode_s=float(figures.get("mode_s") or 0.0),
            mode_switches=int(figures.get("mode_switches") or 0),
        )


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
    smooth: Smoothness = field(default_factory=Smoothness)

    def add_command(
        self, *, t: float, v: float, omega: float, period: float, reached_at: float | None
    ) -> None:
        """The command (``v`` m/s, ``omega`` rad/s) the world applied at tick time ``t``
        (s) for ``period`` s; only ticks before ``reached_at`` (s) count."""
        if reached_at is not None and t >= reached_at:
            return
        if not period > 0.0:
            raise ValueError(f"period must be > 0 s, got {period!r}")
        if not (math.isfinite(v) and math.isfinite(omega)):
            v = omega = 0.0  # what the world applies instead
        s = self.smooth
        dv, dw = v - s.prev[0], omega - s.prev[1]
        acc = (dv / period, dw / period)
        s.steps += 1
        s.seconds += period
        s.sum_dv += abs(dv)
        s.sum_dw += abs(dw)
        s.sum_jerk2 += ((acc[0] - s.prev_acc[0]) / period) ** 2
        s.sum_ajerk2 += ((acc[1] - s.prev_acc[1]) / period) ** 2
        s.prev_acc = acc
        s.prev = (v, omega)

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
        mode: str = "",
    ) -> None:
        """One filter record answering the observation at ``stamp`` (s).

        ``speed``/``nominal_speed``: |u| and |u_nom| (m/s; NaN when the controller does
        not report them: the step is left out of the slowdown); ``period``: the control
        period (s) the step stands for; ``reached_at``: when the robot reached its goal
        (s), None if not (yet); ``mode``: the controller's mode ("" when it reports none).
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
        self.smooth.add_record(
            stamp=stamp, hold=hold, mode=mode, period=period, reached_at=reached_at
        )

    def watch(self, t: float, moved: float, reached_at: float | None) -> bool:
        """The stall check at tick time ``t`` (s); True when it newly stalled here."""
        if self.deadlock_at is None and reached_at is None and still(float(moved)):
            self.deadlock_at = float(t)
            return True
        return False


def smoothness(parts: Sequence[Smoothness]) -> dict[str, float | int | None]:
    """The smoothness figures of one robot's sums, or of several robots' pooled
    (JSON-ready; None where nothing was counted).

    Keys: ``hold_switches_per_min`` (hold switches per robot-minute of filter records),
    ``mode_switches_per_min`` (mode switches per robot-minute of records with a mode;
    None when no record reported one),
    ``dv_per_step`` / ``domega_per_step`` (mean |dv| m/s, |d omega| rad/s between
    consecutive ticks), ``dv_per_s`` / ``domega_per_s`` (the same per second of driving:
    m/s^2, rad/s^2), ``jerk_rms`` (m/s^3), ``angular_jerk_rms`` (rad/s^3), and the
    counts they come from: ``steps``, ``command_s`` (s), ``record_s`` (s),
    ``hold_switches``, ``mode_s`` (s) and ``mode_switches``. Pool entries with
    ``smoothness([Smoothness.from_figures(e) ...])``.

    >>> smoothness([Smoothness()])["dv_per_s"] is None
    True
    """
    steps = sum(p.steps for p in parts)
    secs = sum(p.seconds for p in parts)
    rec_s = sum(p.record_s for p in parts)
    switches = sum(p.hold_switches for p in parts)
    mode_s = sum(p.mode_s for p in parts)
    mode_switches = sum(p.mode_switches for p in parts)
    dv, dw = sum(p.sum_dv for p in parts), sum(p.sum_dw for p in parts)

    def ratio(a: float, b: float) -> float | None:
        return a / b if b > 0 else None

    def rms(total: float) -> float | None:
        return math.sqrt(total / steps) if steps else None

    return {
        "hold_switches_per_min": ratio(60.0 * switches, rec_s),
        "mode_switches_per_min": ratio(60.0 * mode_switches, mode_s),
        "dv_per_step": ratio(dv, steps),
        "domega_per_step": ratio(dw, steps),
        "dv_per_s": ratio(dv, secs),
        "domega_per_s": ratio(dw, secs),
        "jerk_rms": rms(sum(p.sum_jerk2 for p in parts)),
        "angular_jerk_rms": rms(sum(p.sum_ajerk2 for p in parts)),
        "steps": steps,
        "command_s": round(secs, 9),
        "record_s": round(rec_s, 9),
        "hold_switches": switches,
        "mode_s": round(mode_s, 9),
        "mode_switches": mode_switches,
    }


def pooled_smoothness(robots: Sequence[Mapping[str, Any]]) -> dict[str, float | int | None]:
    """:func:`smoothness` of several robots' summary entries (their ``"smoothness"``)
    pooled: every robot's ticks weigh the same."""
    return smoothness(
        [Smoothness.from_figures(r["smoothness"]) for r in robots if r.get("smoothness")]
    )


def watch_tick(
    stall: StallWatch,
    books: Sequence[RobotBook],
    xy: np.ndarray,
    t: float,
    reached_at: Sequence[float | None],
) -> list[tuple[int, float]]:
    """One tick of the stall check, as the world makes it: push the ``(n, 2)`` centres
    ``xy`` (m) at time ``t`` (s) and book every robot that stands still there
    (:meth:`RobotBook.watch`); ``reached_at[i]`` is when robot ``i`` reached its goal by
    ``t`` (s) or None. Returns ``(robot index, net motion m)`` of each newly stalled one."""
    stall.push(xy)
    moved = stall.moved()
    if moved is None:
        return []
    return [
        (int(i), float(moved[i]))
        for i in np.flatnonzero(still_mask(moved))
        if books[i].watch(t, moved[i], reached_at[i])
    ]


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
        "smoothness": smoothness([book.smooth]),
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
        "smoothness": pooled_smoothness(robots),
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
