"""Every hold of a run, from its log: when each robot's filter held its circulation, how
far from its goal the hold began and how far back it led, and what ended it.

A hold is a run of filter records with ``hold`` set (:class:`schemas.messages.FilterRecord`).
A record whose event names a new hold (``hold``, e.g. ``stall+hold``: a stalled hold
turned round in one step) starts a new one even when the flag stays set. What ended a
hold is the event of the record that ended it, the new hold's ``+hold`` left out
(``stall``, ``retreat``, ``clear``, ``progress``, ``goal_in_view``, ``push`` for ce-cbf,
:mod:`agents.policy`); a controller that records no events (``ce-cbf-paper``) gives
``""``. Distances are of the robot's centre from the goal in force, at the last pose at
or before each record (m).

>>> import numpy as np
>>> from tools.log.runlog import RobotSeries
>>> series = RobotSeries(
...     name="tb0",
...     pose=np.array([[t, -t, 0.0, 0.0] for t in (0.0, 1.0, 2.0, 3.0)]),
...     filter=np.array([[t, 1.0, h, 0, 0, 0, 0, 1] for t, h in ((0, 0), (1, 1), (2, 1), (3, 0))]),
...     mode=np.array(["free", "hold", "hold", "free"], dtype=object),
...     event=np.array(["", "hold", "", "clear"], dtype=object),
...     goal=(1.0, 0.0),
... )
>>> [(s.start, s.end, s.start_distance, s.farthest, s.ended_by) for s in hold_spans(series)]
[(1.0, 3.0, 2.0, 3.0, 'clear')]
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import asdict, dataclass

import numpy as np

from tools.log.runlog import RobotSeries, goal_at


@dataclass(frozen=True)
class HoldSpan:
    """One hold of one robot.

    Attributes:
        start: stamp of its first record (s).
        end: stamp of the record that ended it (s); None if it still ran at the log's end.
        sense: circulation sense at its start (+1: +pi/2, -1: -pi/2; 0 not reported).
        mode: the record's mode at its start (e.g. ``hold``, ``escape``, ``yield``).
        started_by: the event of its first record (e.g. ``hold``, ``stall+hold``).
        ended_by: the event that ended it, without a new hold's ``+hold`` ("" if none).
        start_distance: goal distance where it began (m): the policy's d0.
        closest: smallest goal distance while it ran (m).
        farthest: largest goal distance while it ran (m).
    """

    start: float
    end: float | None
    sense: int
    mode: str
    started_by: str
    ended_by: str
    start_distance: float
    closest: float
    farthest: float

    @property
    def duration(self) -> float | None:
        """end - start (s); None while it still ran at the log's end."""
        return None if self.end is None else self.end - self.start


def _starts_new(event: str) -> bool:
    return "hold" in event.split("+")


def _ended_by(event: str) -> str:
    return "+".join(e for e in event.split("+") if e and e != "hold")


def hold_spans(series: RobotSeries) -> list[HoldSpan]:
    """The holds of one robot's series, in time order (see the module docstring)."""
    rec = series.filter
    if not rec.shape[0]:
        return []
    t, held, sense = rec[:, 0], rec[:, 2] > 0.5, rec[:, 7]
    events = [str(e or "") for e in series.event] if len(series.event) else [""] * len(t)
    modes = [str(m or "") for m in series.mode] if len(series.mode) else [""] * len(t)
    dist = np.full(len(t), np.nan)
    pose = series.pose
    if pose.shape[0]:
        k = np.searchsorted(pose[:, 0], t + 1e-9, side="right") - 1
        ok = k >= 0
        gap = pose[k[ok], 1:3] - goal_at(series, t[ok])
        dist[ok] = np.hypot(gap[:, 0], gap[:, 1])
    bounds: list[tuple[int, int | None]] = []  # (first record, record that ended it)
    begin: int | None = None
    for i in range(len(t)):
        if begin is not None and (not held[i] or _starts_new(events[i])):
            bounds.append((begin, i))
            begin = None
        if held[i] and begin is None:
            begin = i
    if begin is not None:
        bounds.append((begin, None))
    spans = []
    for b, e in bounds:
        seg = dist[b:e]
        seen = bool(np.isfinite(seg).any())
        spans.append(
            HoldSpan(
                start=float(t[b]),
                end=None if e is None else float(t[e]),
                sense=int(sense[b]),
                mode=modes[b],
                started_by=events[b],
                ended_by="" if e is None else _ended_by(events[e]),
                start_distance=float(dist[b]),
                closest=float(np.nanmin(seg)) if seen else float("nan"),
                farthest=float(np.nanmax(seg)) if seen else float("nan"),
            )
        )
    return spans


def spans_by_robot(robots: Mapping[str, RobotSeries]) -> dict[str, list[HoldSpan]]:
    """:func:`hold_spans` of every robot, by name."""
    return {name: hold_spans(s) for name, s in robots.items()}


def as_json(spans: Mapping[str, list[HoldSpan]]) -> dict[str, list[dict]]:
    """JSON-ready: robot -> list of the spans' fields (``duration`` included)."""
    return {
        name: [{**asdict(s), "duration": s.duration} for s in rows] for name, rows in spans.items()
    }


def format_spans(spans: Mapping[str, list[HoldSpan]]) -> str:
    """A text table of every hold: robot, start and end (s), duration (s), sense, mode,
    d0, closest and farthest goal distance (m), what ended it."""
    lines = [
        f"{'robot':<8} {'start':>7} {'end':>7} {'s':>6} {'sense':>5} {'mode':<7} "
        f"{'d0':>5} {'closest':>7} {'farthest':>8}  ended by"
    ]
    for name, rows in spans.items():
        for s in rows:
            end = "-" if s.end is None else f"{s.end:.2f}"
            dur = "-" if s.duration is None else f"{s.duration:.2f}"
            lines.append(
                f"{name:<8} {s.start:>7.2f} {end:>7} {dur:>6} {s.sense:>+5d} {s.mode:<7} "
                f"{s.start_distance:>5.2f} {s.closest:>7.2f} {s.farthest:>8.2f}  "
                f"{s.ended_by or ('(still holding)' if s.end is None else '-')}"
            )
    n = sum(len(r) for r in spans.values())
    lines.append(f"{n} hold(s) of {len(spans)} robot(s)")
    return "\n".join(lines)
