"""``zencbf agent --robot NAME``: one robot's filter as its own OS process.

The agent subscribes only to its own ``<prefix>/<robot>/scan``, ``pose`` and ``goal``
keys, runs :class:`agents.filter.SafetyFilter` on them and publishes
``<prefix>/<robot>/cmd_vel`` (a ``TwistStamped`` whose stamp echoes the pose it
answers) and ``<prefix>/<robot>/filter`` (the filter record). It never receives
another robot's data. While it runs it holds the liveliness token
``<prefix>/<robot>/agent``, so the world knows it is there.

It answers the newest pose it receives, with the latest goal and the latest scan (and the
pose that scan was taken from). Zenoh keeps order per key but not across keys, so a pose
whose scan is due (one ``scan_time`` after the last scan) waits for that scan, and a pose
waits for the first goal; after ``input_wait`` seconds without them it is answered anyway
(with the last scan, or with zero when there is no scan or goal at all). When
no pose has arrived for ``--world-timeout`` seconds it says so once and goes on
waiting; it resumes as soon as a world publishes again.

Parameters: ``--scenario`` takes the robot's filter parameters and LiDAR set-up from a
scenario file (its ``[filter]`` table merged with the robot's own); ``--variant`` and
``--set NAME=VALUE`` override them. Any standard Zenoh config works (``--zenoh-config``),
so an agent can run on another host connected to the same router.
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
from typing import Any

import numpy as np
import zenoh

from agents.filter import SafetyFilter, StepRecord
from agents.params import FilterParams, ParamError
from agents.standstill import robot_seed
from schemas import keys
from schemas.codec import DecodeError, decode
from schemas.fastenc import FilterRecordEncoder
from schemas.helpers import point_xy
from schemas.messages import (
    FilterRecord,
    Header,
    PointStamped,
    Time,
    Twist,
    TwistStamped,
    Vector3,
)
from schemas.peek import peek_pose, peek_scan
from schemas.wire import AGENT_NODE, BridgeWire, Wire, wire_from_args
from tools.zenoh_conf import add_zenoh_arguments, config_from_args

#: a scan this much older than the newest observation (ns) still belongs to the same run
SCAN_SLACK_NS = 1_000_000_000
#: recent poses kept (by stamp) to find where a delayed scan was taken
POSE_HISTORY = 256


def filter_record_msg(robot: str, stamp: Time, seq: int, rec: StepRecord) -> FilterRecord:
    """The wire form of one filter step of ``robot`` answering the observation ``stamp``."""
    return FilterRecord(
        header=Header(stamp=stamp, frame_id=robot),
        seq=seq,
        variant=rec.variant,
        h=float(rec.h),
        grad_h=np.asarray(rec.grad_h, dtype=np.float64),
        k_cir=float(rec.k_cir),
        k_sts=float(rec.k_sts),
        hold=bool(rec.hold),
        u_nom=np.asarray(rec.u_nom, dtype=np.float64),
        u=np.asarray(rec.u, dtype=np.float64),
        v=float(rec.v),
        omega=float(rec.omega),
        n_points=int(rec.n_points),
        points=np.asarray(rec.points, dtype=np.float32).ravel(),
        status=rec.status,
        reason=rec.reason,
        solve_time_us=float(rec.solve_time_us),
    )


def _ns(t: Time) -> int:
    return t.sec * 1_000_000_000 + t.nanosec


class AgentNode:
    """The Zenoh side of one robot: inputs in, filter, command out."""

    def __init__(
        self,
        session: zenoh.Session,
        robot: str,
        params: FilterParams,
        *,
        prefix: str = keys.DEFAULT_PREFIX,
        rays: int = 360,
        max_range: float = 0.5,
        goal: tuple[float, float] | None = None,
        world_timeout: float = 2.0,
        input_wait: float = 0.5,
        scan_delay: float = 0.0,
        stop: threading.Event | None = None,
        wire: Wire | None = None,
    ) -> None:
        """``wire``: the keys and attachments to speak (default the bridge layout of ``prefix``)."""
        keys.validate_robot_name(robot)
        self.robot = robot
        self.prefix = prefix
        self.filter = SafetyFilter(params, rays=rays, max_range=max_range, seed=robot_seed(robot))
        self.goal = goal
        self.world_timeout = world_timeout
        self.stop = stop or threading.Event()
        self.input_wait = input_wait
        self.scan_delay_ns = int(round(scan_delay * 1e9))
        self._scan: np.ndarray | None = None
        self._scan_ns: int | None = None
        self._scan_period_ns = 0
        self._scan_pose: tuple[float, float, float] | None = None
        self._pose_msg: tuple[Time, tuple[float, float, float]] | None = None  # (stamp, pose)
        self._latest_ns: int | None = None
        self._pose_hist: dict[int, tuple[float, float, float]] = {}
        self._last_stamp = Time()
        self._pose_since = 0.0
        self.stale_scans = 0
        self._last_pose_wall = time.monotonic()
        self._world_missing = False
        self._warned: set[str] = set()
        self.steps = 0
        self.dropped: dict[str, int] = {}
        self.wire = wire or BridgeWire(prefix)
        self._end = self.wire.open(session, AGENT_NODE, robot=robot)
        self._cmd = self._end.publisher(robot, "cmd_vel")
        self._rec = self._end.publisher(robot, "filter", encoder=FilterRecordEncoder().encode)
        # Inputs are handled right in Zenoh's callback threads, under one lock: no hand-off
        # to another thread between a pose arriving and its command leaving.
        self._lock = threading.Lock()
        self._subs = [
            self._end.subscribe(robot, topic, self._on(topic)) for topic in ("scan", "pose", "goal")
        ]
        # Declared last: once the world sees the token, the subscriptions above exist.
        self._end.hold_agent_token(robot)

    def _drop(self, kind: str, exc: Exception) -> None:
        self.dropped[kind] = self.dropped.get(kind, 0) + 1
        if kind not in self._warned:
            self._warned.add(kind)
            print(f"agent {self.robot}: dropped a malformed {kind}: {exc}", file=sys.stderr)

    def _say_once(self, kind: str, message: str) -> None:
        if kind not in self._warned:
            self._warned.add(kind)
            print(f"agent {self.robot}: {message}", file=sys.stderr)

    def handle(self, tag: str, payload: bytes) -> None:
        """Take one input; answer the waiting pose as soon as what it needs is there."""
        try:
            if tag == "scan":
                # Read in place: the stamp, the period and the ranges are all the agent uses.
                sec, nsec, scan_time, ranges = peek_scan(payload)
                t_ns = sec * 1_000_000_000 + nsec
                self._check_clock(t_ns, slack_ns=SCAN_SLACK_NS)
                if self._scan_ns is None or t_ns > self._scan_ns:
                    self._scan, self._scan_ns = ranges, t_ns
                    self._scan_pose = None
                    if scan_time > 0 and math.isfinite(scan_time):
                        self._scan_period_ns = int(round(scan_time * 1e9))
            elif tag == "goal":
                xy = point_xy(decode(PointStamped, payload))
                if all(math.isfinite(c) for c in xy):
                    self.goal = xy
            elif tag == "pose":
                sec, nsec, x, y, yaw = peek_pose(payload)
                self._check_clock(sec * 1_000_000_000 + nsec, slack_ns=0)
                self._pose_msg = (Time(sec, nsec), (x, y, yaw))  # only the newest is answered
                self._pose_since = time.monotonic()
                self._last_pose_wall = self._pose_since
                if self._world_missing:
                    self._world_missing = False
                    print(f"agent {self.robot}: world is back", file=sys.stderr)
        except DecodeError as exc:
            self._drop(tag, exc)
            return
        self._try_answer()

    def _check_clock(self, t_ns: int, *, slack_ns: int) -> None:
        """Reset when an observation is older than the newest seen: a new world started.

        Poses never go back within a run; a scan may be older than the newest pose by
        its delay, so for scans only a jump back of more than ``slack_ns`` counts.
        """
        if self._latest_ns is not None and t_ns < self._latest_ns - slack_ns:
            print(
                f"agent {self.robot}: the clock went back; a new run, filter reset", file=sys.stderr
            )
            self.filter.reset()
            self._scan = self._scan_ns = self._scan_pose = None
            self._pose_msg = None
            self._pose_hist.clear()
            self._latest_ns = t_ns
        elif self._latest_ns is None or t_ns > self._latest_ns:
            self._latest_ns = t_ns

    def _waiting_for(self, t_ns: int) -> str | None:
        """What the pose stamped ``t_ns`` still lacks: "goal", "scan" or None.

        Zenoh keeps order per key, not across keys, so the scan of a tick may arrive
        after its pose: a scan is due at the pose's stamp when one scan period has
        passed since the last scan (half a millisecond of slack for float stamps).
        """
        if self.goal is None:
            return "goal"
        if self._scan_ns is None:
            # The first scan is captured at the start and published `delay` later.
            return "scan" if t_ns >= self.scan_delay_ns - 500_000 else "first scan"
        captured_by = t_ns - self.scan_delay_ns  # newest capture time published by now
        if self._scan_period_ns and captured_by >= self._scan_ns + self._scan_period_ns - 500_000:
            return "scan"
        return None

    def _try_answer(self, *, force: bool = False) -> None:
        if self._pose_msg is None:
            return
        stamp, pose = self._pose_msg
        t_ns = _ns(stamp)
        lacking = self._waiting_for(t_ns)
        if lacking not in (None, "first scan") and not force:
            return
        self._pose_msg = None
        self._last_stamp = stamp
        self._pose_hist[t_ns] = pose
        while len(self._pose_hist) > POSE_HISTORY:
            del self._pose_hist[next(iter(self._pose_hist))]
        if self._scan_ns is not None and self._scan_pose is None:
            # The pose stamped like the scan is where it was taken from (a delayed scan
            # looks it up in the recent poses); one whose pose never came (joined late)
            # is taken from the current pose.
            self._scan_pose = self._pose_hist.get(self._scan_ns, pose)
        if lacking == "first scan":  # nothing can have arrived yet
            self._cmd.put(self._twist(stamp, 0.0, 0.0))
            return
        if lacking == "goal" or self._scan is None:
            what = "goal" if lacking == "goal" else "scan"
            self._say_once(f"no-{what}", f"no {what} after {self.input_wait} s; commanding zero")
            self._cmd.put(self._twist(stamp, 0.0, 0.0))
            return
        if lacking == "scan":
            self.stale_scans += 1
            self._say_once(
                "stale", f"scan due at t={stamp.to_sec():.3f} s missing; using the last one"
            )
        (v, w), rec = self.filter.step(self._scan, pose, self.goal, scan_pose=self._scan_pose)
        # The record just before the command: the two leave in one batch (one wake-up of
        # Zenoh's sender here and of the router), for a few microseconds of command latency.
        self._rec.put(filter_record_msg(self.robot, stamp, self._rec.seq, rec))
        self._cmd.put(self._twist(stamp, v, w))
        self.steps += 1

    def _twist(self, stamp: Time, v: float, omega: float) -> TwistStamped:
        """The unicycle command (v m/s, omega rad/s) answering the observation ``stamp``."""
        return TwistStamped(
            Header(stamp, self.robot),
            Twist(Vector3(float(v), 0.0, 0.0), Vector3(0.0, 0.0, float(omega))),
        )

    def _on(self, tag: str):
        def on_sample(sample: zenoh.Sample) -> None:
            payload = sample.payload.to_bytes()
            with self._lock:
                try:
                    self.handle(tag, payload)
                except Exception as exc:  # a bug must not silence the robot's inputs
                    self._say_once(f"error-{tag}", f"error handling a {tag}: {exc!r}")

        return on_sample

    def run(self) -> None:
        """Serve until ``stop`` is set (inputs arrive on Zenoh's threads; this is the watchdog)."""
        while not self.stop.wait(0.05):
            with self._lock:
                self._watchdog()

    def _watchdog(self) -> None:
        now = time.monotonic()
        if self._pose_msg is not None and now - self._pose_since > self.input_wait:
            self._try_answer(force=True)
        if not self._world_missing and now - self._last_pose_wall > self.world_timeout:
            self._world_missing = True
            # Whatever drives this robot (a bridged ROS 2 base, say) must not keep going.
            self._cmd.put(self._twist(self._last_stamp, 0.0, 0.0))
            self._say_once("world", f"no pose for {self.world_timeout} s; waiting for a world")
            self._warned.discard("world")


def _parse_goal(text: str) -> tuple[float, float]:
    try:
        x, y = (float(c) for c in text.split(","))
    except ValueError:
        raise argparse.ArgumentTypeError(f"--goal must be X,Y in metres, got {text!r}") from None
    return (x, y)


def _parse_set(text: str) -> tuple[str, Any]:
    name, sep, value = text.partition("=")
    if not sep:
        raise argparse.ArgumentTypeError(f"--set must be NAME=VALUE, got {text!r}")
    try:
        return name.strip(), json.loads(value)
    except json.JSONDecodeError:
        return name.strip(), value


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("--robot", required=True, help="robot name ([a-z0-9_]+)")
    parser.add_argument("--scenario", help="take filter parameters and LiDAR set-up from here")
    parser.add_argument("--variant", help="filter variant (overrides the scenario)")
    parser.add_argument(
        "--set",
        action="append",
        type=_parse_set,
        default=[],
        metavar="NAME=VALUE",
        help="override one filter parameter (repeatable), e.g. --set k_abs=0.1",
    )
    parser.add_argument("--goal", type=_parse_goal, help="initial goal X,Y (m) until one arrives")
    parser.add_argument("--rays", type=int, help="LiDAR rays (default: scenario's, else 360)")
    parser.add_argument(
        "--range", type=float, help="LiDAR range, m (default: scenario's, else 0.5)"
    )
    parser.add_argument(
        "--scan-delay", type=float, help="LiDAR delay, s (default: scenario's, else 0)"
    )
    parser.add_argument(
        "--world-timeout", type=float, default=2.0, help="seconds without a pose before warning"
    )
    add_zenoh_arguments(parser)


def params_from_args(args: argparse.Namespace) -> tuple[FilterParams, int, float, float]:
    """Filter parameters and LiDAR (rays, range m, delay s) from the command line."""
    mapping: dict[str, Any] = {}
    rays, rng, delay = 360, 0.5, 0.0
    if args.scenario:
        from world.scenario import load_scenario

        sc = load_scenario(args.scenario)
        mapping.update(sc.robot_params(args.robot))
        rays, rng, delay = sc.lidar.rays, sc.lidar.range, sc.lidar.delay
    if args.variant:
        mapping["variant"] = args.variant
    mapping.update(dict(args.set))
    return (
        FilterParams.from_mapping(mapping),
        args.rays if args.rays is not None else rays,
        args.range if args.range is not None else rng,
        args.scan_delay if args.scan_delay is not None else delay,
    )


def main(args: argparse.Namespace) -> int:
    try:
        keys.validate_robot_name(args.robot)
        params, rays, rng, delay = params_from_args(args)
        wire = wire_from_args(args)
    except (ParamError, ValueError, KeyError) as exc:
        print(f"error: {exc}", file=sys.stderr)
        return 2
    stop = threading.Event()
    for sig in (signal.SIGINT, signal.SIGTERM):
        signal.signal(sig, lambda *_: stop.set())
    with zenoh.open(config_from_args(args)) as session:
        node = AgentNode(
            session,
            args.robot,
            params,
            prefix=args.prefix,
            rays=rays,
            max_range=rng,
            goal=args.goal,
            world_timeout=args.world_timeout,
            scan_delay=delay,
            stop=stop,
            wire=wire,
        )
        # What start-up made lives as long as the process: the collector need not look at it
        # again (its full passes over numpy, zenoh and osqp objects cost steps).
        gc.collect()
        gc.freeze()
        node.run()
    return 0
