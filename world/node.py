"""``zencbf world SCENARIO``: the world process.

One process simulates every robot of a scenario (:class:`world.sim.Sim`) and talks to
the agents only through Zenoh keys (:mod:`schemas.keys`): per robot it publishes
``scan`` (every LiDAR period, ``[lidar] delay`` after its capture, stamped with the
capture time), ``pose`` (every tick) and ``goal`` (at start, when it
changes, and once per simulated second), plus ``world/clock``, ``world/events`` and
``world/map``; it applies the ``cmd_vel`` it receives.

Clocks:

* ``lockstep`` (default): tick k publishes the observations stamped ``k * dt`` and
  waits until every live agent has answered with a command carrying that stamp, or
  until ``--timeout`` wall seconds have passed (a robot that did not answer gets zero
  velocity for that tick). Results are deterministic and runs go as fast as the
  agents allow.
* ``realtime``: ticks at wall-clock rate and holds each robot's latest command; a
  robot whose command is older than ``--timeout`` is stopped.

An agent is live while its liveliness token ``<prefix>/<robot>/agent`` exists: when
it disappears the robot is braked to zero at once and stays where it is, an obstacle
for the others, and an ``agent_lost`` event is published.
"""

from __future__ import annotations

import argparse
import gc
import json
import math
import signal
import sys
import threading
import time
from collections import deque
from collections.abc import Callable
from dataclasses import dataclass, field

import numpy as np
import zenoh

from schemas import keys, validate
from schemas.bus import Inbox, Received
from schemas.codec import DecodeError, decode
from schemas.fastenc import PoseEncoder, ScanEncoder
from schemas.helpers import clock_msg, header, point_msg, point_xy, transform_msg
from schemas.messages import PointStamped, StaticMap, TFMessage, Time, WorldEvent
from schemas.peek import peek_filter, peek_frame_id, peek_twist
from schemas.robot import ROBOT_RADIUS
from schemas.scenario import Polygon, Scenario, ScenarioError, load_scenario
from schemas.session import add_zenoh_arguments, config_from_args
from schemas.wire import BridgeWire, Publisher, Wire, wire_from_args
from world import outcome
from world.sim import Sim

#: default wall-clock timeouts (s) of the two clocks
DEFAULT_TIMEOUT = {"lockstep": 2.0, "realtime": 0.5}
#: input stamps may be this far (s) ahead of / behind the world's clock; beyond, refused
STAMP_AHEAD_S, STAMP_BEHIND_S = 0.001, 10.0
#: |u| or |u_nom| (m/s) of a filter record beyond this is absurd
FILTER_SPEED_MAX = 10.0
#: the summary's kind of each input tag
KIND = {"cmd": "cmd_vel", "goal": "goal", "filter": "filter"}


def static_map_msg(scenario: Scenario, stamp_s: float) -> StaticMap:
    """The scenario's obstacles, robots and goals as a :class:`StaticMap` message."""
    sizes, points = [], []
    for o in scenario.obstacles:
        if isinstance(o, Polygon):
            sizes.append(len(o.vertices))
            points.extend(c for v in o.vertices for c in v)
    return StaticMap(
        header=header(stamp_s, "world"),
        scenario=scenario.name,
        scenario_toml=scenario.source_text,
        segments=scenario.segments().astype(np.float64).ravel(),
        circles=scenario.circles().astype(np.float64).ravel(),
        polygon_sizes=np.array(sizes, dtype=np.uint32),
        polygon_points=np.array(points, dtype=np.float64),
        robot_names=scenario.robot_names(),
        robot_goals=np.array([c for r in scenario.robots for c in r.goal], dtype=np.float64),
        robot_radius=ROBOT_RADIUS,
    )


def scan_encoders(scenario: Scenario) -> list[ScanEncoder]:
    """One scan encoder per robot of ``scenario`` (in its robot order), for its LiDAR:
    ``rays`` rays over a full turn from angle 0, ranges up to ``range`` (m). Their bytes
    are those of ``encode(scan_msg(...))``, built without message objects."""
    lidar = scenario.lidar
    return [
        ScanEncoder(
            n,
            angle_min=0.0,
            angle_increment=2.0 * math.pi / lidar.rays,
            range_min=0.0,
            range_max=lidar.range,
            scan_time=lidar.period,
        )
        for n in scenario.robot_names()
    ]


def _stamp_key(t: Time) -> tuple[int, int]:
    return (t.sec, t.nanosec)


@dataclass
class RobotBook(outcome.RobotBook):
    """What the world process learns about one robot beyond physics: the outcome's
    bookkeeping (:class:`world.outcome.RobotBook`) and the agent's link."""

    live: bool = False
    ever_live: bool = False
    last_cmd: tuple[float, float] = (0.0, 0.0)
    last_cmd_wall: float = -math.inf
    matched: bool = False


@dataclass
class WorldOptions:
    """How the world process runs (see ``zencbf world --help``)."""

    clock: str = "lockstep"
    timeout: float | None = None
    wait_agents: float = 30.0
    await_recorder: bool = False
    await_clock_subscriber: bool = False
    stop_at_goal: bool = True
    progress: Callable[[float, int, int], None] | None = None
    extra: dict = field(default_factory=dict)

    @property
    def timeout_s(self) -> float:
        return DEFAULT_TIMEOUT[self.clock] if self.timeout is None else self.timeout


class WorldNode:
    """The world's Zenoh side: publishes observations, collects commands, steps the sim."""

    def __init__(
        self,
        scenario: Scenario,
        session: zenoh.Session,
        *,
        prefix: str = keys.DEFAULT_PREFIX,
        options: WorldOptions | None = None,
        stop: threading.Event | None = None,
        wire: Wire | None = None,
    ) -> None:
        """``wire``: the keys and attachments to speak (default the bridge layout of ``prefix``).

        Long on purpose: every publisher, subscriber and token of the world is declared here, in the
        order Zenoh needs them.
        """
        self.scenario = scenario
        self.session = session
        self.prefix = prefix
        self.opt = options or WorldOptions()
        self.stop = stop or threading.Event()
        self.sim = Sim(scenario)
        self.names = scenario.robot_names()
        self.index = {n: i for i, n in enumerate(self.names)}
        self.book = {n: RobotBook() for n in self.names}
        self.bounds = scenario.bounds()  # where goals may be set
        self.wire = wire or BridgeWire(prefix)
        self._end = self.wire.open(session, "zencbf_world")
        self._pub: dict[tuple[str, str], Publisher] = {}
        for n in self.names:
            for topic in ("scan", "pose", "goal"):
                self._pub[(n, topic)] = self._end.publisher(n, topic)
        for topic in ("clock", "events", "map"):
            self._pub[("world", topic)] = self._end.publisher(keys.WORLD, topic)
        # On the ros2 wire, /tf (world -> each robot) too, for RViz and the like.
        self._tf = self._end.publisher(keys.WORLD, "tf") if self.wire.name == "ros2" else None
        # Commands and filter records are taken in Zenoh's callback threads (under _cond):
        # the loop wakes once per tick, when the last awaited command is in, not once per
        # message. Goals and liveliness change the sim or the waited-for set, so they go
        # through the inbox to the loop's thread, which _cond wakes.
        self._cond = threading.Condition()
        self._stamp: tuple[int, int] | None = None  # the tick whose commands are awaited
        self._pending: set[str] = set()
        # key -> robot, to find a message's robot without parsing its key
        self._robot_at = {
            self.wire.robot_key(n, t): n for n in self.names for t in ("goal", "cmd_vel", "filter")
        }
        self.inbox = Inbox()
        self.inbox.subscribe(session, self.wire.all_robots_key("goal"), "goal", wake=self._wake)
        self._end.announce_all("goal", self.names)
        self._subs = [
            self._end.subscribe_all(topic, self.names, self._taker(tag))
            for topic, tag in (("cmd_vel", "cmd"), ("filter", "filter"))
        ]
        self._agent_tokens: dict[str, set[str]] = {}  # robot -> its agents' live token keys
        self._liveliness = session.liveliness().declare_subscriber(
            self.wire.agents_token_expr, self._on_liveliness, history=True
        )
        self.recorder_live = threading.Event()
        if self.opt.await_recorder:
            self._recorder_sub = session.liveliness().declare_subscriber(
                self.wire.recorder_token_key(), self._on_recorder, history=True
            )
        self._cmds = np.zeros((len(self.names), 2))
        self._event_log: list[dict] = []
        self._warned: set[str] = set()
        self._end_stamp: tuple[int, int] | None = None
        self._stall = outcome.StallWatch(len(self.names), scenario.dt)
        self._stall.push(self.sim.poses()[:, :2])
        self._scan_sent: dict[tuple[int, int], float] = {}
        self._scan_queue: deque[tuple[int, float, np.ndarray]] = deque()
        self._latency: list[float] = []
        self.wall_s = 0.0
        self.loop_s = 0.0
        # Encoded without message objects: bytes as encode(scan_msg(...)), encode(pose_msg(...)).
        self._scan_enc = scan_encoders(scenario)
        self._pose_enc = PoseEncoder("world")

    # ---- inputs ---------------------------------------------------------------------

    def _on_liveliness(self, sample: zenoh.Sample) -> None:
        key = str(sample.key_expr)
        robot = self.wire.agent_of_token(key)
        if robot is None:
            return
        # A robot is live while any token of its agent is (on the ros2 wire a restarted
        # agent's token has a new key, and the old one may be seen to go after it came).
        held = self._agent_tokens.setdefault(robot, set())
        was = bool(held)
        if sample.kind == zenoh.SampleKind.PUT:
            held.add(key)
        else:
            held.discard(key)
        if bool(held) == was:
            return
        tag = "alive" if held else "lost"
        self.inbox.put(Received(tag, key, robot.encode(), None))
        self._wake()

    def _on_recorder(self, sample: zenoh.Sample) -> None:
        if sample.kind == zenoh.SampleKind.PUT:
            self.recorder_live.set()
        self._wake()

    def _wake(self) -> None:
        """Wake the loop waiting in :meth:`_await_commands` (an inbox item is there)."""
        with self._cond:
            self._cond.notify()

    def _taker(self, tag: str) -> Callable[[zenoh.Sample], None]:
        """A callback handling ``tag`` samples in Zenoh's thread, for the tick awaited."""

        def on_sample(sample: zenoh.Sample) -> None:
            item = Received(tag, str(sample.key_expr), sample.payload.to_bytes(), None)
            with self._cond:
                robot = self._handle(item, self._stamp)
                if robot is not None and robot in self._pending:
                    self._pending.discard(robot)
                    if not self._pending:
                        self._cond.notify()

        return on_sample

    def _take_inbox(self, stamp: tuple[int, int] | None) -> None:
        """Handle every queued goal and liveliness change (in the loop's thread)."""
        while (item := self.inbox.get_nowait()) is not None:
            with self._cond:
                self._handle(item, stamp)

    def _warn_once(self, kind: str, message: str) -> None:
        if kind not in self._warned:
            self._warned.add(kind)
            print(f"world: {message} (further ones are counted, not printed)", file=sys.stderr)

    def _robot_of(self, item: Received) -> str | None:
        """The robot whose goal, command or record ``item`` is (a dict look-up of its key)."""
        return self._robot_at.get(item.key)

    def _handle(self, item: Received, stamp: tuple[int, int] | None) -> str | None:
        """Apply one input; return the robot name when it is a command answering ``stamp``."""
        if item.tag in ("alive", "lost"):
            self._liveness(item.payload.decode(), item.tag == "alive")
            return None
        robot = self._robot_of(item)
        if robot is None:
            return None
        book = self.book[robot]
        try:
            if item.tag == "cmd":
                msg = peek_twist(item.payload)  # (sec, nanosec, v, omega), read in place
            elif item.tag == "goal":
                msg = decode(PointStamped, item.payload)
            else:
                msg = peek_filter(item.payload)  # the few fields kept here, read in place
            bad, once = self._nonsense(item, robot, msg), "absurd"
        except DecodeError as exc:
            bad, once = f"malformed: {exc}", "malformed"
        if bad is not None:  # dropped: the last good value stays
            kind = KIND[item.tag]
            book.bad_messages[kind] = book.bad_messages.get(kind, 0) + 1
            self._warn_once(f"{once}-{kind}", f"dropped a {kind} from {robot}: {bad}")
            return None
        if item.tag == "goal":
            xy = point_xy(msg)
            i = self.index[robot]
            if tuple(self.sim.goals()[i]) != xy:
                self.sim.set_goal(i, xy)
                self._event("goal_changed", robot, x=xy[0], y=xy[1])
            return None
        if item.tag == "filter":
            if self._end_stamp is not None and (msg.sec, msg.nanosec) >= self._end_stamp:
                book.variant = msg.variant
                return None  # answers the final state, after the last step
            reached = self.sim.reached_times()[self.index[robot]]
            book.add_record(
                stamp=msg.stamp,
                variant=msg.variant,
                hold=msg.hold,
                k_sts=msg.k_sts,
                speed=msg.speed,
                nominal_speed=msg.nominal_speed,
                status=msg.status,
                period=self.scenario.dt,
                reached_at=None if math.isnan(reached) else float(reached),
                mode=msg.mode,
            )
            return None
        sec, nsec, v, w = msg
        book.last_cmd = (v, w)
        book.last_cmd_wall = time.monotonic()
        sent = self._scan_sent.get((sec, nsec))
        if sent is not None:
            self._latency.append(book.last_cmd_wall - sent)
        if stamp is not None and (sec, nsec) == stamp:
            self._cmds[self.index[robot]] = (v, w)
            return robot
        return None

    def _nonsense(self, item: Received, robot: str, msg) -> str | None:
        """Why a decoded input makes no sense (:mod:`schemas.validate`), or None."""
        now = self.sim.time
        if item.tag == "goal":
            h = msg.header
            t, bad = h.stamp.to_sec(), validate.goal(h.frame_id, *point_xy(msg), self.bounds)
        elif item.tag == "cmd":
            sec, nsec, v, w = msg
            lim = self.sim.limits
            t = sec + nsec * 1e-9
            bad = validate.command(
                peek_frame_id(item.payload), robot, v, w, v_max=lim.v_max, omega_max=lim.omega_max
            )
        else:
            t, fid = msg.stamp, peek_frame_id(item.payload)
            bad = validate.filter_record(
                fid, robot, msg.k_sts, msg.u_nom, msg.u, speed_max=FILTER_SPEED_MAX, sense=msg.sense
            )
        return bad or validate.stamp(
            t, now, ahead=STAMP_AHEAD_S, behind=STAMP_BEHIND_S, what="the world's clock"
        )

    def _liveness(self, robot: str, alive: bool) -> None:
        book = self.book.get(robot)
        if book is None:
            return
        book.matched = False  # a new or departed agent: its subscriptions are asked anew
        if alive and not book.live:
            if book.ever_live:
                book.restarts += 1
            book.live = book.ever_live = True
            self._event("agent_joined", robot)
        elif not alive and book.live:
            book.live = False
            book.agent_lost += 1
            self._cmds[self.index[robot]] = 0.0
            book.last_cmd = (0.0, 0.0)
            self._event("agent_lost", robot)

    # ---- outputs --------------------------------------------------------------------

    def _event(self, kind: str, robot: str = "", other: str = "", x=None, y=None, detail=""):
        if x is None and robot in self.index:
            x, y = self.sim.poses()[self.index[robot], :2]
        ev = WorldEvent(
            header=header(self.sim.time, "world"),
            seq=self._pub[("world", "events")].seq,
            kind=kind,
            robot=robot,
            other=other,
            x=float(x or 0.0),
            y=float(y or 0.0),
            detail=detail,
        )
        self._pub[("world", "events")].put(ev)
        self._event_log.append({"t": self.sim.time, "kind": kind, "robot": robot, "other": other})

    def publish_static(self) -> None:
        """Publish the map and every robot's goal (late joiners get them within 1 s)."""
        self._pub[("world", "map")].put(static_map_msg(self.scenario, self.sim.time))
        for n, g in zip(self.names, self.sim.goals(), strict=True):
            self._pub[(n, "goal")].put(point_msg(self.sim.time, "world", g[0], g[1]))

    def publish_observations(self) -> Time:
        """Publish clock, scans (when due) and poses for the current tick; return its stamp."""
        t = self.sim.time
        stamp = Time.from_sec(t)
        self._pub[("world", "clock")].put(clock_msg(t))
        if self.sim.tick % self.scenario.scan_every == 0:
            # Captured now, published `delay` later with the capture stamp.
            due = self.sim.tick + self.scenario.scan_delay_ticks
            self._scan_queue.append((due, t, self.sim.scans()))
        if self._scan_queue and self._scan_queue[0][0] <= self.sim.tick:
            self._scan_sent[_stamp_key(stamp)] = time.monotonic()
            if len(self._scan_sent) > 256:
                del self._scan_sent[next(iter(self._scan_sent))]
        due = []
        while self._scan_queue and self._scan_queue[0][0] <= self.sim.tick:
            _, captured, scans = self._scan_queue.popleft()
            due.append((Time.from_sec(captured), scans))
        # Robot by robot, its scans then its pose: an agent gets both at once (one wake-up)
        # and starts on them while the others' observations are still going out.
        for i, (x, y, th) in enumerate(self.sim.poses().tolist()):
            n = self.names[i]
            for captured_stamp, scans in due:
                self._pub[(n, "scan")].put_bytes(self._scan_enc[i].encode(captured_stamp, scans[i]))
            self._pub[(n, "pose")].put_bytes(self._pose_enc.encode(stamp, x, y, th))
        if self._tf is not None:
            poses = self.sim.poses().tolist()
            tfs = [transform_msg(t, "world", n, *p) for n, p in zip(self.names, poses, strict=True)]
            self._tf.put(TFMessage(tfs))
        return stamp

    # ---- the loops ------------------------------------------------------------------

    def wait_for_agents(self) -> None:
        """Before tick 0: wait until every robot's agent is ready, and the recorder when
        ``await_recorder``, and until its clock publisher has a subscriber when
        ``await_clock_subscriber`` (or ``wait_agents`` s)."""
        deadline = time.monotonic() + self.opt.wait_agents
        last_static = -math.inf
        recorder = self.recorder_live if self.opt.await_recorder else None
        while not self.stop.is_set() and not (
            all(self.ready(n) for n in self.names)
            and (recorder is None or recorder.is_set())
            and self._clock_watched()
        ):
            now = time.monotonic()
            if now >= deadline:
                missing = [n for n in self.names if not self.ready(n)]
                if missing:
                    print(f"world: starting without agents for {missing}", file=sys.stderr)
                if recorder is not None and not recorder.is_set():
                    print("world: starting without the recorder", file=sys.stderr)
                if not self._clock_watched():
                    print("world: starting without a clock subscriber", file=sys.stderr)
                return
            if now - last_static > 0.5:
                self.publish_static()
                last_static = now
            item = self.inbox.get(timeout=min(0.02, deadline - now))
            if item is not None:
                with self._cond:
                    self._handle(item, None)
        # Let the agents' subscriptions settle at the router before tick 0.
        self.publish_static()

    def _clock_watched(self) -> bool:
        """False only while ``await_clock_subscriber`` and no subscriber matches the
        clock yet (Zenoh's matching status of the world's own clock publisher, so the
        first tick's clock reaches it)."""
        return not self.opt.await_clock_subscriber or self._pub[("world", "clock")].matched

    def ready(self, robot: str) -> bool:
        """The robot's agent is live and subscribed to its scan, pose and goal keys.

        Zenoh routes a put only to subscriptions the publisher already knows of, so an
        agent whose token is visible but whose subscriptions are not yet matched would
        miss observations; lockstep waits only for ready agents.
        """
        book = self.book[robot]
        if not book.live:
            return False
        if not book.matched:  # asking Zenoh costs ~15 us a key: once per agent is enough
            book.matched = all(self._pub[(robot, t)].matched for t in ("scan", "pose", "goal"))
        return book.matched

    def _all_reached(self) -> bool:
        return self.sim.all_reached()

    def _step(self) -> None:
        reached = self.sim.reached_times()
        for i, n in enumerate(self.names):  # the smoothness of what the world applies
            self.book[n].add_command(
                t=self.sim.time,
                v=float(self._cmds[i, 0]),
                omega=float(self._cmds[i, 1]),
                period=self.scenario.dt,
                reached_at=None if math.isnan(reached[i]) else float(reached[i]),
            )
        info = self.sim.step(self._cmds)
        self._watch_progress()
        for ev in info.events:
            name = self.names[ev.robot]
            self._event(ev.kind, name, ev.other, ev.position[0], ev.position[1])
        for i in np.flatnonzero(info.bad_command):
            self._event("bad_command", self.names[i], detail="non-finite command replaced by 0")

    def _watch_progress(self) -> None:
        """Flag a deadlock: away from its goal, the robot stood still (net displacement
        over the last :data:`world.outcome.STILL_FOR` s; :mod:`world.outcome`)."""
        reached = [None if math.isnan(r) else float(r) for r in self.sim.reached_times()]
        books = [self.book[n] for n in self.names]
        poses = self.sim.poses()[:, :2]
        for i, moved in outcome.watch_tick(self._stall, books, poses, self.sim.time, reached):
            detail = f"moved {moved:.3f} m in the last {outcome.STILL_FOR} s"
            self._event("deadlock", self.names[i], detail=detail)

    def run(self) -> dict:
        """Run the scenario to its end (duration, all goals reached, or ``stop``)."""
        t0 = time.monotonic()
        self.wait_for_agents()
        self._event("run_started", detail=json.dumps({"clock": self.opt.clock}))
        start_wall = time.monotonic()
        ticks = self.scenario.ticks
        static_every = max(1, int(round(1.0 / self.scenario.dt)))
        timeout = self.opt.timeout_s
        while self.sim.tick < ticks and not self.stop.is_set():
            if self.sim.tick % static_every == 0 and self.sim.tick:
                self.publish_static()
            if self.opt.clock == "lockstep":
                self._lockstep_tick(timeout)
            else:
                self._realtime_tick(start_wall, timeout)
            if self.opt.progress is not None:
                reached = int((~np.isnan(self.sim.reached_times())).sum())
                self.opt.progress(self.sim.time, reached, len(self.names))
            if self.opt.stop_at_goal and self._all_reached():
                break
        self.loop_s = time.monotonic() - start_wall
        # The final state goes on the wire too, so a log holds every pose the run had.
        last_t = self.sim.time - self.scenario.dt  # the last observation that was stepped on
        # Set before the final poses go out: an agent's answer to them (not booked) can be
        # back in a callback thread before publish_observations() returns.
        self._end_stamp = _stamp_key(Time.from_sec(self.sim.time))
        self.publish_observations()
        self._drain(0.2)
        if self.opt.clock == "lockstep" and self.sim.tick:
            # A record travels apart from its command: on a loaded machine the last
            # tick's may come seconds after the 0.2 s above. Wait for it (at most 10 s;
            # only live agents are waited for, so a dead one costs nothing here).
            self._drain(10.0, until=lambda: self._have_records(last_t))
        self.wall_s = time.monotonic() - t0
        with self._cond:  # late records may still be arriving on Zenoh's threads
            summary = self.summary()
        self._event("run_finished", detail=json.dumps(summary))
        return summary

    def _lockstep_tick(self, timeout: float) -> None:
        self._take_inbox(None)
        stamp = _stamp_key(Time.from_sec(self.sim.time))
        with self._cond:  # awaited before anything is published: no answer comes too early
            self._cmds[:] = 0.0
            self._pending = {n for n in self.names if self.ready(n)}
            self._stamp = stamp
        self.publish_observations()
        self._await_commands(stamp, time.monotonic() + timeout, timeout)
        self._step()

    def _await_commands(self, stamp: tuple[int, int], deadline: float, timeout: float) -> None:
        """Sleep until every awaited robot answered ``stamp``, its agent left, or ``deadline``."""
        while True:
            self._take_inbox(stamp)
            with self._cond:
                self._pending = {n for n in self._pending if self.book[n].live}
                if not self._pending:
                    break
                left = deadline - time.monotonic()
                if left <= 0:
                    for n in self._pending:
                        self.book[n].timeouts += 1
                    missing = sorted(self._pending)
                    self._warn_once("timeout", f"no command within {timeout} s from {missing}")
                    break
                if self.inbox.empty():
                    self._cond.wait(left)
        with self._cond:
            self._stamp = None
            self._pending = set()

    def _realtime_tick(self, start_wall: float, timeout: float) -> None:
        self.publish_observations()
        due = start_wall + (self.sim.tick + 1) * self.scenario.dt
        while True:
            left = due - time.monotonic()
            if left <= 0:
                break
            item = self.inbox.get(timeout=left)
            if item is not None:
                with self._cond:
                    self._handle(item, None)
        now = time.monotonic()
        for n, b in self.book.items():
            fresh = b.live and now - b.last_cmd_wall <= timeout
            self._cmds[self.index[n]] = b.last_cmd if fresh else (0.0, 0.0)
        self._step()

    def _drain(self, seconds: float, *, until: Callable[[], bool] | None = None) -> None:
        """Take in what is still arriving (late filter records) for ``seconds``, or until
        ``until()`` (checked under the lock) is true."""
        end = time.monotonic() + seconds
        while (left := end - time.monotonic()) > 0:
            if until is not None:
                with self._cond:
                    if until():
                        return
                left = min(left, 0.01)
            item = self.inbox.get(timeout=left)
            if item is not None:
                with self._cond:
                    self._handle(item, None)

    def _have_records(self, t_last: float) -> bool:
        """Every live agent's filter record for the observation at ``t_last`` (s) is in."""
        return all(not b.live or b.circulating_t >= t_last - 1e-9 for b in self.book.values())

    # ---- results --------------------------------------------------------------------

    def summary(self) -> dict:
        """The run's outcome, JSON-ready (:func:`world.outcome.run_summary`)."""
        robots = outcome.sim_robot_summaries(self.sim, self.book, self._stall.moved())
        return outcome.run_summary(
            scenario_name=self.scenario.name,
            expect=self.scenario.expect,
            robots=robots,
            contacts=self.sim.summary()["contacts"],
            sim_s=self.sim.time,
            ticks=self.sim.tick,
            clock=self.opt.clock,
            wall_s=self.wall_s,
            loop_s=self.loop_s,
            latency_s=self._latency,
            events=self._event_log,
        )


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("scenario", help="built-in scenario name or path to a .toml file")
    parser.add_argument(
        "--clock", choices=("lockstep", "realtime"), default="lockstep", help="(default lockstep)"
    )
    parser.add_argument(
        "--realtime",
        dest="clock",
        action="store_const",
        const="realtime",
        help="= --clock realtime",
    )
    parser.add_argument("--duration", type=float, help="simulated seconds (overrides the file)")
    parser.add_argument(
        "--timeout",
        type=float,
        help="wall seconds: lockstep waits this long for a command (default 2.0); "
        "realtime stops a robot whose command is older (default 0.5)",
    )
    parser.add_argument(
        "--wait-agents",
        type=float,
        default=30.0,
        help="wall seconds to wait for every agent before tick 0 (default 30; 0: don't)",
    )
    parser.add_argument(
        "--await-recorder",
        action="store_true",
        help="before tick 0, wait (like --wait-agents) for a recorder of this prefix",
    )
    parser.add_argument(
        "--await-clock-subscriber",
        action="store_true",
        help="before tick 0, wait (like --wait-agents) until something subscribes to the "
        "world's clock, e.g. a monitor sampling the run from its first tick (bench scale)",
    )
    parser.add_argument(
        "--run-to-end",
        action="store_true",
        help="keep going for the whole duration even when every robot is at its goal",
    )
    parser.add_argument("--summary", metavar="FILE.json", help="write the run's summary here")
    add_zenoh_arguments(parser)


def main(args: argparse.Namespace) -> int:
    try:
        scenario = load_scenario(args.scenario)
        if args.duration is not None:
            scenario = scenario.with_overrides(duration=args.duration)
    except ScenarioError as exc:
        print(f"error: {exc}", file=sys.stderr)
        return 2
    stop = threading.Event()
    for sig in (signal.SIGINT, signal.SIGTERM):
        signal.signal(sig, lambda *_: stop.set())
    options = WorldOptions(
        clock=args.clock,
        timeout=args.timeout,
        wait_agents=args.wait_agents,
        await_recorder=args.await_recorder,
        await_clock_subscriber=args.await_clock_subscriber,
        stop_at_goal=not args.run_to_end,
    )
    with zenoh.open(config_from_args(args)) as session:
        wire = wire_from_args(args)
        node = WorldNode(scenario, session, options=options, stop=stop, wire=wire)
        gc.collect()  # start-up's objects live as long as the process: not collected again
        gc.freeze()
        summary = node.run()
    if args.summary:
        with open(args.summary, "w") as f:
            json.dump(summary, f, indent=2)
    print(json.dumps({k: summary[k] for k in ("scenario", "success", "sim_s", "wall_s")}))
    return 0
