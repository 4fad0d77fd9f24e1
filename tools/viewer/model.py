"""The run as the viewer knows it, and the picture of one instant.

:class:`RunState` takes decoded wire messages (:meth:`RunState.ingest`) from a log or a
live session and keeps, per robot, time series of poses, goals, filter records, closest
LiDAR return, scans and GP points. :meth:`RunState.snapshot` answers "what did the run
look like at sim time t": one :class:`RobotView` per robot plus the contacts so far.

All times are simulation times (the messages' header stamps) in seconds; lengths in m,
angles in rad, speeds in m/s; positions in the world frame.

Filter states (the robot colours), decided per filter record by :func:`filter_state`:

* ``FREE``: no obstacle seen, or the filter left the nominal input alone;
* ``ACTIVE``: the CBF changed the nominal input (beyond the input bounds' clipping);
* ``CIRCULATING``: the circulation input is on (``k_sts > 0``);
* ``HOLDING``: the circulation is held (``hold``);
* ``UNKNOWN``: no filter record yet.

The controller's **mode** (``FilterRecord.mode``, e.g. ce-cbf's free, hold, escape,
yield, push; empty when it reports none) and circulation **sense** of the latest
record go into :class:`RobotView` too; the scene colours a robot by its mode when it
has one (:func:`tools.viewer.scene.body_color`), by its filter state otherwise.
"""

from __future__ import annotations

import math
import re
import threading
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from schemas.helpers import yaw_of
from tools.viewer.series import Series, Stamped
from world.outcome import STILL_FOR, is_circulating, still

FREE, ACTIVE, CIRCULATING, HOLDING, UNKNOWN = range(5)
STATE_NAMES: tuple[str, ...] = ("free", "CBF active", "circulating", "holding", "no data")

#: |u - clip(u_nom)| (m/s) above which the CBF counts as active
ACTIVE_TOL = 1e-4
#: the speed shown is the displacement over this many seconds
SPEED_WINDOW_S = 0.5
#: trail length shown (s)
TRAIL_S = 30.0
#: at most this many points per trail
TRAIL_POINTS = 150

#: the filter series' columns; ``mode`` is an index into :attr:`RunState.mode_names`
#: (-1: no mode reported), ``sense`` +1, -1 or 0 (not reported)
_FILTER_COLUMNS = ("k_cir", "k_sts", "hold", "h", "u", "u_nom", "state", "mode", "sense")
_MODE_COLUMN = 1 + _FILTER_COLUMNS.index("mode")


def filter_state(
    *, hold: bool, k_sts: float, status: str, u: np.ndarray, u_nom: np.ndarray, bound: float | None
) -> int:
    """The colour state of one filter record (see the module docstring).

    ``u``, ``u_nom``: (2,) world-frame inputs (m/s); ``bound``: the per-axis input bound
    (m/s) the QP enforces, or None when unknown (then any difference counts).
    """
    if hold:
        return HOLDING
    if is_circulating(hold, k_sts):
        return CIRCULATING
    if status == "no_obstacle":
        return FREE
    nominal = np.asarray(u_nom, dtype=float)[:2]
    if bound is not None:
        nominal = np.clip(nominal, -bound, bound)
    diff = np.asarray(u, dtype=float)[:2] - nominal
    return ACTIVE if float(np.hypot(diff[0], diff[1])) > ACTIVE_TOL else FREE


@dataclass(frozen=True)
class Event:
    """One world event: ``kind`` as on the wire, at sim time ``t`` (s) and (x, y) (m)."""

    t: float
    kind: str
    robot: str
    other: str
    x: float
    y: float


@dataclass(frozen=True)
class ScanRecord:
    """One LiDAR sweep in the robot frame: ray j at ``angle_min + j * increment`` (rad)."""

    angle_min: float
    increment: float
    range_max: float
    ranges: np.ndarray  # (n_rays,) float32, m


@dataclass
class RobotTrack:
    """Everything known about one robot, as time series (see :class:`Series`).

    ``pose`` columns x, y, yaw; ``goal`` x, y; ``filter`` k_cir, k_sts, hold, h, |u|,
    |u_nom|, state, mode (index into :attr:`RunState.mode_names`, -1 none), sense;
    ``closest`` the minimum range of each scan (m).
    """

    name: str
    pose: Series = field(default_factory=lambda: Series(3))
    goal: Series = field(default_factory=lambda: Series(2))
    filter: Series = field(default_factory=lambda: Series(len(_FILTER_COLUMNS)))
    closest: Series = field(default_factory=lambda: Series(1))
    scans: Stamped = field(default_factory=Stamped)
    gp_points: Stamped = field(default_factory=Stamped)
    variant: str = ""


@dataclass
class RobotView:
    """One robot at one instant (what the scene draws and the panel lists)."""

    name: str
    x: float
    y: float
    yaw: float
    state: int
    goal: tuple[float, float] | None
    trail: np.ndarray  # (m, 2) m, oldest first
    returns: np.ndarray  # (k, 2) m, world-frame LiDAR returns of the latest scan
    speed: float  # m/s, from the poses
    reached: bool
    lost: bool
    stuck: bool
    k_cir: float
    h: float
    closest: float | None  # m
    u: float  # |u| m/s
    mode: str = ""  # the controller's mode in the latest record ("" none reported)
    sense: int = 0  # its circulation sense: +1, -1, 0 not reported

    @property
    def circulating(self) -> bool:
        return self.state in (CIRCULATING, HOLDING)

    @property
    def status(self) -> str:
        """One word for the panel: agent lost, reached, stuck, holding, circulating, ..."""
        if self.lost:
            return "agent lost"
        if self.reached:
            return "reached"
        if self.stuck:
            return "stuck"
        if self.state == HOLDING:
            return "holding"
        if self.state == CIRCULATING:
            return "circulating"
        return "moving" if self.speed > 0.005 else "waiting"


@dataclass
class Snapshot:
    """The run at sim time ``t`` (s): robots in natural name order, contact points (c, 2) in m."""

    t: float
    robots: list[RobotView]
    contacts: np.ndarray
    running: bool = True


def natural_key(name: str) -> tuple:
    """Sort key putting ``tb2`` before ``tb10``."""
    return tuple(int(p) if p.isdigit() else p for p in re.split(r"(\d+)", name))


def _stamp(header: Any) -> float:
    return header.stamp.sec + header.stamp.nanosec * 1e-9


class RunState:
    """The viewer's model of one run; thread-safe (one lock around ingest and reads).

    Feed it with :meth:`ingest` (decoded :mod:`schemas.messages` objects); read it with
    :meth:`snapshot`, :meth:`history` and :meth:`gp_points`.
    """

    def __init__(self, *, keep_heavy: int | None = None) -> None:
        """``keep_heavy``: keep only this many scans / GP point sets per robot (live view);
        None keeps them all (a replay needs every one)."""
        self.lock = threading.RLock()
        self.robots: dict[str, RobotTrack] = {}
        self.static_map: Any | None = None
        self.params: dict[str, Any] = {}  # robot -> agents.params.FilterParams
        self.events: list[Event] = []
        self.clock = 0.0
        self.finished = False
        self.keep_heavy = keep_heavy
        self.undecodable = 0
        #: every mode name seen, in order of first appearance (the filter rows index it)
        self.mode_names: list[str] = []
        self._mode_index: dict[str, int] = {}

    # ---- input ----------------------------------------------------------------------

    def track(self, name: str) -> RobotTrack:
        """The track of robot ``name``, created on first use."""
        with self.lock:
            tr = self.robots.get(name)
            if tr is None:
                tr = self.robots[name] = RobotTrack(name)
            return tr

    def ingest(self, owner: str, topic: str, msg: Any) -> None:
        """Take one decoded message from key ``<prefix>/<owner>/<topic>``."""
        with self.lock:
            if owner == "world":
                self._ingest_world(topic, msg)
            else:
                self._ingest_robot(self.track(owner), topic, msg)

    def _ingest_world(self, topic: str, msg: Any) -> None:
        if topic == "clock":
            self.clock = max(self.clock, msg.clock.sec + msg.clock.nanosec * 1e-9)
        elif topic == "map":
            if self.static_map is None or msg.scenario_toml != self.static_map.scenario_toml:
                self._set_map(msg)
        elif topic == "events":
            ev = Event(_stamp(msg.header), msg.kind, msg.robot, msg.other, msg.x, msg.y)
            self.events.append(ev)
            if ev.kind == "run_finished":
                self.finished = True
            if ev.kind == "goal_changed" and ev.robot:
                self.track(ev.robot).goal.append(ev.t, (ev.x, ev.y))

    def _set_map(self, msg: Any) -> None:
        self.static_map = msg
        for i, name in enumerate(msg.robot_names):
            tr = self.track(name)
            g = np.asarray(msg.robot_goals, dtype=float)
            if len(tr.goal) == 0 and 2 * i + 1 < g.size:
                tr.goal.append(-math.inf, (g[2 * i], g[2 * i + 1]))
        self.params = robot_params(msg.scenario_toml, list(msg.robot_names))

    def _ingest_robot(self, tr: RobotTrack, topic: str, msg: Any) -> None:
        if topic == "pose":
            p = msg.pose
            tr.pose.append(_stamp(msg.header), (p.position.x, p.position.y, yaw_of(p.orientation)))
        elif topic == "goal":
            tr.goal.append(_stamp(msg.header), (msg.point.x, msg.point.y))
        elif topic == "scan":
            t = _stamp(msg.header)
            ranges = np.asarray(msg.ranges, dtype=np.float32)
            finite = ranges[np.isfinite(ranges)]
            tr.closest.append(t, (float(finite.min()) if finite.size else msg.range_max,))
            rec = ScanRecord(msg.angle_min, msg.angle_increment, msg.range_max, ranges)
            tr.scans.append(t, rec)
            if self.keep_heavy is not None:
                tr.scans.keep_last(self.keep_heavy)
        elif topic == "filter":
            t = _stamp(msg.header)
            tr.variant = msg.variant
            params = self.params.get(tr.name)
            bound = getattr(params, "input_bound", None)
            state = filter_state(
                hold=msg.hold,
                k_sts=msg.k_sts,
                status=msg.status,
                u=msg.u,
                u_nom=msg.u_nom,
                bound=bound,
            )
            u = float(np.hypot(*np.asarray(msg.u, dtype=float)[:2]))
            un = float(np.hypot(*np.asarray(msg.u_nom, dtype=float)[:2]))
            mode = self._mode_code(msg.mode)
            row = (msg.k_cir, msg.k_sts, float(msg.hold), msg.h, u, un, state, mode, msg.sense)
            tr.filter.append(t, row)
            pts = np.asarray(msg.points, dtype=np.float32).reshape(-1, 2)
            tr.gp_points.append(t, pts)
            if self.keep_heavy is not None:
                tr.gp_points.keep_last(self.keep_heavy)

    def _mode_code(self, mode: str) -> int:
        """The index of ``mode`` in :attr:`mode_names` (added on first sight); -1 for ""."""
        if not mode:
            return -1
        code = self._mode_index.get(mode)
        if code is None:
            code = self._mode_index[mode] = len(self.mode_names)
            self.mode_names.append(mode)
        return code

    # ---- output ---------------------------------------------------------------------

    def time_span(self) -> tuple[float, float]:
        """(first, last) pose time over all robots (s); (0, 0) before any pose."""
        with self.lock:
            spans = [s for tr in self.robots.values() if (s := tr.pose.span) is not None]
        if not spans:
            return 0.0, 0.0
        return min(s[0] for s in spans), max(s[1] for s in spans)

    def latest_time(self) -> float:
        """The newest sim time seen (clock or pose), s."""
        return max(self.clock, self.time_span()[1])

    def robot_names(self) -> list[str]:
        """Robot names in natural order (tb2 before tb10)."""
        with self.lock:
            return sorted(self.robots, key=natural_key)

    def snapshot(self, t: float, *, trail_s: float = TRAIL_S) -> Snapshot:
        """The run at sim time ``t`` (s)."""
        with self.lock:
            events = [e for e in self.events if e.t <= t]
            views = [
                self._view(self.robots[name], t, events, trail_s)
                for name in sorted(self.robots, key=natural_key)
            ]
            contacts = np.array(
                [(e.x, e.y) for e in events if e.kind == "contact_start"], dtype=float
            ).reshape(-1, 2)
            running = not any(e.kind == "run_finished" for e in events)
        return Snapshot(
            t=t, robots=[v for v in views if v is not None], contacts=contacts, running=running
        )

    def _view(
        self, tr: RobotTrack, t: float, events: list[Event], trail_s: float
    ) -> RobotView | None:
        pose = tr.pose.at(t)
        if pose is None:
            return None
        _, x, y, yaw = pose
        goal_row = tr.goal.at(t)
        goal = None if goal_row is None else (float(goal_row[1]), float(goal_row[2]))
        trail = tr.pose.window(t - trail_s, t)[:, 1:3]
        if len(trail) > TRAIL_POINTS:
            trail = trail[np.linspace(0, len(trail) - 1, TRAIL_POINTS).astype(int)]
        frow = tr.filter.at(t)
        state = UNKNOWN if frow is None else int(frow[7])
        code = -1 if frow is None else int(frow[_MODE_COLUMN])
        crow = tr.closest.at(t)
        reached = lost = False
        for e in events:
            if e.robot != tr.name:
                continue
            if e.kind == "goal_reached":
                reached = True
            elif e.kind == "goal_changed":
                reached = False
            elif e.kind == "agent_lost":
                lost = True
            elif e.kind == "agent_joined":
                lost = False
        return RobotView(
            name=tr.name,
            x=float(x),
            y=float(y),
            yaw=float(yaw),
            state=state,
            goal=goal,
            trail=np.array(trail),
            returns=self._returns(tr, t),
            speed=_speed(tr.pose, t),
            reached=reached,
            lost=lost,
            stuck=not reached and _stuck(tr.pose, t),
            k_cir=0.0 if frow is None else float(frow[1]),
            h=math.nan if frow is None else float(frow[4]),
            closest=None if crow is None else float(crow[1]),
            u=0.0 if frow is None else float(frow[5]),
            mode=self.mode_names[code] if code >= 0 else "",
            sense=0 if frow is None else int(frow[_MODE_COLUMN + 1]),
        )

    def _returns(self, tr: RobotTrack, t: float) -> np.ndarray:
        found = tr.scans.at(t)
        if found is None:
            return np.zeros((0, 2))
        ts, scan = found
        pose = tr.pose.at(ts)
        if pose is None:
            return np.zeros((0, 2))
        return scan_points(scan, pose[1], pose[2], pose[3])

    def gp_points(self, name: str, t: float) -> np.ndarray:
        """The GP training points (N, 2) (m, world frame) of the latest record <= ``t``."""
        with self.lock:
            tr = self.robots.get(name)
            found = None if tr is None else tr.gp_points.at(t)
        return np.zeros((0, 2)) if found is None else np.asarray(found[1], dtype=float)

    def history(self, name: str, t: float, window_s: float) -> dict[str, np.ndarray]:
        """Series of robot ``name`` over ``[t - window_s, t]``: keys ``t_filter``, ``k_cir``,
        ``u`` (m/s), ``t_scan``, ``closest`` (m); each a 1-D array."""
        with self.lock:
            tr = self.robots.get(name)
            if tr is None:
                empty = np.zeros(0)
                return dict(t_filter=empty, k_cir=empty, u=empty, t_scan=empty, closest=empty)
            f = np.array(tr.filter.window(t - window_s, t))
            c = np.array(tr.closest.window(t - window_s, t))
        return dict(t_filter=f[:, 0], k_cir=f[:, 1], u=f[:, 5], t_scan=c[:, 0], closest=c[:, 1])


def scan_points(scan: ScanRecord, x: float, y: float, yaw: float) -> np.ndarray:
    """World-frame returns (k, 2) (m) of ``scan`` taken at pose (x, y, yaw); rays with no
    return (range >= range_max, or not finite) are left out."""
    r = np.asarray(scan.ranges, dtype=float)
    ang = yaw + scan.angle_min + scan.increment * np.arange(r.size)
    hit = np.isfinite(r) & (r < scan.range_max) & (r > 0.0)
    r, ang = r[hit], ang[hit]
    return np.column_stack((x + r * np.cos(ang), y + r * np.sin(ang)))


def _speed(pose: Series, t: float) -> float:
    i = pose.index_at(t)
    if i < 1:
        return 0.0
    j = pose.index_at(t - SPEED_WINDOW_S)
    j = max(0, min(j, i - 1))
    a, b = pose.rows[j], pose.rows[i]
    dt = b[0] - a[0]
    return float(math.hypot(b[1] - a[1], b[2] - a[2]) / dt) if dt > 0 else 0.0


def _stuck(pose: Series, t: float) -> bool:
    """Stood still over the last :data:`world.outcome.STILL_FOR` s: the net displacement
    between the poses then and now (:func:`world.outcome.still`), as the world decides."""
    span = pose.span
    if span is None or t - span[0] < STILL_FOR - 1e-9:
        return False
    now, then = pose.at(t), pose.at(t - STILL_FOR + 1e-9)
    if now is None or then is None:
        return False
    return still(math.hypot(now[1] - then[1], now[2] - then[2]))


def robot_params(scenario_toml: str, names: list[str]) -> dict[str, Any]:
    """Each robot's :class:`agents.params.FilterParams` from the map's scenario text.

    A scenario that does not parse gives the defaults for every robot (the viewer only
    uses them for the heat map and the input bound), never an error.
    """
    from agents.params import FilterParams, ParamError
    from schemas.scenario import ScenarioError, parse_scenario

    out: dict[str, Any] = {}
    scenario = None
    if scenario_toml:
        try:
            scenario = parse_scenario(scenario_toml, source="<map scenario>")
        except (ScenarioError, ValueError):
            scenario = None
    for name in names:
        try:
            values = scenario.robot_params(name) if scenario is not None else {}
            out[name] = FilterParams.from_mapping(values)
        except (KeyError, ParamError, TypeError, ValueError):
            out[name] = FilterParams()
    return out
