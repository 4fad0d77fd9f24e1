"""``zencbf agent --robot NAME``: one robot's controller as its own OS process.

The agent subscribes only to its own ``<prefix>/<robot>/scan``, ``pose`` and ``goal``
keys, runs the robot's controller (:mod:`agents.controller`; by default the ``ce-cbf``
safety filter, any other by ``--variant``, :mod:`agents.registry`) on them and publishes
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

Parameters: ``--scenario`` takes the robot's controller, its parameters and the LiDAR
set-up from a scenario file (its ``[filter]`` table merged with the robot's own);
``--variant`` and ``--set NAME=VALUE`` override them; what the controller does not take
is refused (exit 2) before the agent joins. A controller that raises, answers a
non-finite command or hangs past ``--step-deadline`` gets the robot a zero command,
reported once with its traceback and counted (FilterRecord status, the summary's
``controller_faults``). Any standard Zenoh config works (``--zenoh-config``),
so an agent can run on another host connected to the same router.
"""

from __future__ import annotations

import argparse
import gc
import math
import os
import queue
import signal
import sys
import threading
import time
import traceback
from dataclasses import dataclass
from typing import Any

import numpy as np
import zenoh

from agents import registry
from agents.controller import (
    Command,
    Controller,
    ControllerError,
    Observation,
    label,
    pair,
    ray_angles,
    real,
    sense,
)
from agents.guard import fault_command, guarded_step
from agents.standstill import robot_seed
from schemas import keys, validate
from schemas.codec import DecodeError, decode
from schemas.fastenc import FilterRecordEncoder
from schemas.helpers import point_xy, yaw_from_quaternion
from schemas.messages import (
    FilterRecord,
    Header,
    PointStamped,
    Time,
    Twist,
    TwistStamped,
    Vector3,
)
from schemas.peek import peek_frame_id, peek_pose_raw, peek_scan
from schemas.robot import ROBOT_RADIUS
from schemas.session import add_zenoh_arguments, config_from_args
from schemas.wire import AGENT_NODE, BridgeWire, Wire, wire_from_args

#: a scan this much older than the newest observation (ns) still belongs to the same run
SCAN_SLACK_NS = 1_000_000_000
#: recent poses kept (by stamp) to find where a delayed scan was taken
POSE_HISTORY = 256
#: the job asking the controller's thread for reset(seed=...)
_RESET = object()
#: while a world is served, a pose this far (ns) ahead of the newest is refused as absurd
POSE_AHEAD_NS = 5_000_000_000
#: the agent's watchdog checks its deadlines at most this often (s)
WATCHDOG_MIN_WAIT = 0.05
#: Zenoh's runtime threads in an agent process (the ZENOH_RUNTIME environment variable)
AGENT_ZENOH_RUNTIME = "(rx: (worker_threads: 1))"
#: a goal may be stamped this much after / before the newest pose (ns)
GOAL_STAMP_WINDOW = {"ahead_ns": 1_000_000_000, "behind_ns": 10_000_000_000}


class _Stopped(Exception):
    """The controller's thread was asked to end."""


def filter_record_msg(
    robot: str, stamp: Time, seq: int, variant: str, cmd: Command, solve_time_us: float
) -> FilterRecord:
    """The wire form of one step of ``robot``'s controller ``variant`` (the name as given)
    answering the observation ``stamp``."""
    points = np.asarray(cmd.points, dtype=np.float32).reshape(-1, 2)
    return FilterRecord(
        header=Header(stamp=stamp, frame_id=robot),
        seq=seq,
        variant=variant,
        h=real(cmd.h),
        grad_h=pair(cmd.grad_h),
        k_cir=real(cmd.k_cir),
        k_sts=real(cmd.k_sts),
        hold=bool(cmd.hold),
        u_nom=pair(cmd.u_nom),
        u=pair(cmd.u),
        v=real(cmd.v),
        omega=real(cmd.omega),
        n_points=int(points.shape[0]),
        points=points.ravel(),
        status=str(cmd.status),
        reason=str(cmd.reason),
        solve_time_us=float(solve_time_us),
        mode=label(cmd.mode),
        sense=sense(cmd.sense),
        event=label(cmd.event),
    )


def _ns(t: Time) -> int:
    return t.sec * 1_000_000_000 + t.nanosec


class AgentNode:
    """The Zenoh side of one robot: inputs in, controller, command out.

    Inputs are paired in Zenoh's callback threads (under one lock); each observation
    ready to answer goes to the controller's own thread, so a controller that hangs
    cannot block the inputs: past ``step_deadline`` s the watchdog sends the zero
    command for that observation (status ``controller_timeout``), and every pose that
    arrives while the step still hangs is answered with zero at once.

    Args:
        session: an open Zenoh session.
        robot: the robot's name ([a-z0-9_]+).
        controller: what drives the robot (:class:`agents.controller.Controller`).
        variant: the controller's name as given (recorded in every FilterRecord).
        rays, max_range: the LiDAR the scans come from (count, m).
        robot_radius: body radius (m), passed on in every observation.
        goal: initial goal (m) until one arrives.
        world_timeout: seconds without a pose before saying so and commanding zero.
        input_wait: seconds a pose waits for its scan or goal before it is answered anyway.
        scan_delay: the LiDAR's delay (s) after capture.
        step_deadline: seconds a controller step may take before it is answered with zero.
        seed: the controller's seed (default: :func:`agents.standstill.robot_seed` of the name).
    """

    def __init__(
        self,
        session: zenoh.Session,
        robot: str,
        controller: Controller,
        *,
        variant: str = registry.DEFAULT,
        prefix: str = keys.DEFAULT_PREFIX,
        rays: int = 360,
        max_range: float = 0.5,
        robot_radius: float = 0.1,
        goal: tuple[float, float] | None = None,
        world_timeout: float = 2.0,
        input_wait: float = 0.5,
        scan_delay: float = 0.0,
        step_deadline: float = 1.0,
        seed: int | None = None,
        stop: threading.Event | None = None,
        bounds: validate.Bounds = validate.EVERYWHERE,
        wire: Wire | None = None,
    ) -> None:
        """``wire``: the keys and attachments to speak (default the bridge layout of ``prefix``)."""
        keys.validate_robot_name(robot)
        self.bounds = bounds  # where a goal may be
        self._pose_ns: int | None = None  # stamp of the newest pose taken
        self.robot = robot
        self.prefix = prefix
        self.controller = controller
        self.variant = variant
        self.rays = rays  # what a scan must have
        self.max_range = float(max_range)
        self.robot_radius = float(robot_radius)
        self.seed = robot_seed(robot) if seed is None else int(seed)
        self.step_deadline = float(step_deadline)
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
        self._prev_step_ns: int | None = None
        self._angles: np.ndarray = ray_angles(rays)
        self._pose_since = 0.0
        self.stale_scans = 0
        self._last_pose_wall = time.monotonic()
        self._world_missing = False
        self._warned: set[str] = set()
        self.steps = 0
        self.dropped: dict[str, int] = {}
        self.faults: dict[str, int] = {}
        self.wire = wire or BridgeWire(prefix)
        self._end = self.wire.open(session, AGENT_NODE, robot=robot)
        self._cmd = self._end.publisher(robot, "cmd_vel")
        self._rec = self._end.publisher(robot, "filter", encoder=FilterRecordEncoder().encode)
        # The controller runs in a thread of its own, fed one observation at a time (the
        # newest); _out serialises what the two threads put on the wire.
        self._out = threading.Lock()
        self._jobs: queue.SimpleQueue[Any] = queue.SimpleQueue()  # (stamp, obs) | _RESET | None
        self._jobs.put(_RESET)  # reset(seed=...) before the first step
        self._state = threading.Lock()  # guards _queued, _busy, _hung
        self._queued = 1  # jobs handed over and not yet done (flush waits for 0)
        self._busy: tuple[Time, float] | None = None  # (stamp, monotonic start) of the step
        self._hung = False  # the step in progress is past its deadline and was answered
        self._idle = threading.Event()
        self._worker = threading.Thread(target=self._serve, name=f"{robot}-controller", daemon=True)
        self._worker.start()
        # Inputs are handled right in Zenoh's callback threads, under one lock.
        self._lock = threading.Lock()
        self._subs = [
            self._end.subscribe(robot, topic, self._on(topic)) for topic in ("scan", "pose", "goal")
        ]
        # Declared last: once the world sees the token, the subscriptions above exist.
        self._end.hold_agent_token(robot)

    def _drop(self, kind: str, what: str, once: str) -> None:
        """Count a dropped ``kind`` input; print ``what`` the first time for ``once``."""
        self.dropped[kind] = self.dropped.get(kind, 0) + 1
        if once not in self._warned:
            self._warned.add(once)
            print(
                f"agent {self.robot}: dropped a {what} (further ones are counted)", file=sys.stderr
            )

    def _untimely(self, t_ns: int, *, ahead_ns: int, behind_ns: int) -> str | None:
        """Why a stamp does not fit the run being served, or None.

        While a world is served (a pose taken in the last ``world_timeout`` s), a stamp
        more than ``ahead_ns`` after or ``behind_ns`` before the newest pose is refused
        (``behind_ns`` < 0: it must be that much after). Once the world has been quiet that
        long any stamp from 0 on is taken: a new or resumed world may start anywhere.
        """
        if t_ns < 0:
            return f"header.stamp {t_ns * 1e-9:.9f} s is before the clock's start (0 s)"
        if self._pose_ns is None or time.monotonic() - self._last_pose_wall > self.world_timeout:
            return None
        if -behind_ns <= t_ns - self._pose_ns <= ahead_ns:
            return None
        return (
            f"header.stamp {t_ns * 1e-9:.9f} s does not fit the newest pose's "
            f"{self._pose_ns * 1e-9:.9f} s (at most {ahead_ns * 1e-9:g} s after, "
            f"{behind_ns * 1e-9:g} s before)"
        )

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
                bad = validate.scan(
                    peek_frame_id(payload), self.robot, ranges, self.rays, scan_time
                ) or self._untimely(t_ns, ahead_ns=SCAN_SLACK_NS, behind_ns=SCAN_SLACK_NS)
                if bad is not None:
                    self._drop(tag, f"{tag}: {bad}", tag)
                    return
                self._check_clock(t_ns, slack_ns=SCAN_SLACK_NS)
                if self._scan_ns is None or t_ns > self._scan_ns:
                    self._scan, self._scan_ns = ranges, t_ns
                    self._scan_pose = None
                    if scan_time > 0 and math.isfinite(scan_time):
                        self._scan_period_ns = int(round(scan_time * 1e9))
            elif tag == "goal":
                msg = decode(PointStamped, payload)
                bad = validate.goal(msg.header.frame_id, *point_xy(msg), self.bounds)
                bad = bad or self._untimely(_ns(msg.header.stamp), **GOAL_STAMP_WINDOW)
                if bad is not None:
                    self._drop(tag, f"{tag}: {bad}", tag)
                    return
                self.goal = point_xy(msg)
            elif tag == "pose":
                sec, nsec, (x, y, z, *q) = peek_pose_raw(payload)
                t_ns = sec * 1_000_000_000 + nsec
                bad = validate.pose(peek_frame_id(payload), x, y, z, tuple(q)) or self._untimely(
                    t_ns, ahead_ns=POSE_AHEAD_NS, behind_ns=-1
                )
                if bad is not None:
                    self._drop(tag, f"{tag}: {bad}", tag)
                    return
                self._check_clock(t_ns, slack_ns=0)
                self._pose_ns = t_ns
                yaw = yaw_from_quaternion(*q)
                self._pose_msg = (Time(sec, nsec), (x, y, yaw))  # only the newest is answered
                self._pose_since = time.monotonic()
                self._last_pose_wall = self._pose_since
                if self._world_missing:
                    self._world_missing = False
                    print(f"agent {self.robot}: world is back", file=sys.stderr)
        except DecodeError as exc:
            self._drop(tag, f"malformed {tag}: {exc}", f"{tag}-malformed")
            return
        self._try_answer()

    def _check_clock(self, t_ns: int, *, slack_ns: int) -> None:
        """Reset when an observation is older than the newest seen: a new world started.

        Poses never go back within a run; a scan may be older than the newest pose by
        its delay, so for scans only a jump back of more than ``slack_ns`` counts.
        """
        if self._latest_ns is not None and t_ns < self._latest_ns - slack_ns:
            print(
                f"agent {self.robot}: the clock went back from {self._latest_ns * 1e-9:.3f} s to "
                f"{t_ns * 1e-9:.3f} s; a new run, filter reset",
                file=sys.stderr,
            )
            self._request_reset()
            self._scan = self._scan_ns = self._scan_pose = None
            self._prev_step_ns = None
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
            with self._out:
                self._cmd.put(self._twist(stamp, 0.0, 0.0))
            return
        if lacking == "goal" or self._scan is None:
            what = "goal" if lacking == "goal" else "scan"
            self._say_once(f"no-{what}", f"no {what} after {self.input_wait} s; commanding zero")
            with self._out:
                self._cmd.put(self._twist(stamp, 0.0, 0.0))
            return
        if lacking == "scan":
            self.stale_scans += 1
            self._say_once(
                "stale", f"scan due at t={stamp.to_sec():.3f} s missing; using the last one"
            )
        dt = 0.0 if self._prev_step_ns is None else max(0.0, (t_ns - self._prev_step_ns) * 1e-9)
        self._prev_step_ns = t_ns
        scan = self._scan
        if scan.shape[0] != self._angles.shape[0]:
            self._angles = ray_angles(int(scan.shape[0]))
        obs = Observation(
            stamp=t_ns * 1e-9,
            dt=dt,
            pose=pose,
            goal=self.goal,
            ranges=scan,
            angles=self._angles,
            range_max=self.max_range,
            robot_radius=self.robot_radius,
            scan_pose=self._scan_pose,
            scan_stamp=None if self._scan_ns is None else self._scan_ns * 1e-9,
        )
        with self._state:
            hung = self._hung
            if not hung:
                self._queued += 1
                self._idle.clear()
        if hung:  # the previous step still hangs: zero, at once
            self._answer_fault(stamp, "controller_timeout", "the controller is still busy")
            return
        self._jobs.put((stamp, obs))

    # ---- the controller's thread ------------------------------------------------------

    def _request_reset(self) -> None:
        with self._state:
            self._queued += 1
            self._idle.clear()
        self._jobs.put(_RESET)

    def _next_job(self) -> tuple[bool, tuple[Time, Observation] | None]:
        """Block for the next job; ``(reset first, the newest observation or None)``; the
        observations it overtook are dropped (only the newest is answered)."""
        reset, job, taken = False, None, 0
        item = self._jobs.get()
        while True:
            if item is None:  # stop
                raise _Stopped
            taken += 1
            if item is _RESET:
                reset, job = True, None
            else:
                job = item
            try:
                item = self._jobs.get_nowait()
            except queue.Empty:
                break
        with self._state:
            self._queued -= taken - (job is not None)
            if job is not None:
                self._busy = (job[0], time.monotonic())
            elif self._queued == 0:
                self._idle.set()
        return reset, job

    def _serve(self) -> None:
        """The controller's thread: reset when asked, then step each observation handed over."""
        while True:
            try:
                reset, job = self._next_job()
            except _Stopped:
                self._idle.set()
                return
            if reset:
                try:
                    self.controller.reset(seed=self.seed)
                except Exception:
                    self._report_fault("controller_error", traceback.format_exc(), "reset")
            if job is None:
                continue
            stamp, obs = job
            t0 = time.perf_counter_ns()
            cmd, fault = guarded_step(self.controller, obs)
            took_us = (time.perf_counter_ns() - t0) * 1e-3
            with self._state:
                late = self._hung
                self._busy, self._hung = None, False
            if late:
                self._say_once(
                    "late-step",
                    f"the controller's step took {took_us * 1e-6:.1f} s, past the "
                    f"{self.step_deadline} s deadline; that answer was dropped",
                )
            else:
                if fault is not None:
                    self._report_fault(cmd.status, fault, "step")
                with self._out:
                    rec = filter_record_msg(
                        self.robot, stamp, self._rec.seq, self.variant, cmd, took_us
                    )
                    self._rec.put(rec)
                    self._cmd.put(self._twist(stamp, cmd.v, cmd.omega))
                    self.steps += 1
            with self._state:
                self._queued -= 1
                if self._queued == 0:
                    self._idle.set()

    def _report_fault(self, status: str, detail: str, where: str) -> None:
        """Count a controller fault; print the first of each kind with its traceback."""
        self.faults[status] = self.faults.get(status, 0) + 1
        if status not in self._warned:
            self._warned.add(status)
            print(
                f"agent {self.robot}: controller {self.variant!r} failed in {where}() "
                f"({status}); its robot gets a zero command (further ones are counted):\n"
                f"{detail.rstrip()}",
                file=sys.stderr,
                flush=True,
            )

    def _answer_fault(self, stamp: Time, status: str, reason: str) -> None:
        """Answer ``stamp`` with zero and a record saying why (either thread)."""
        self._report_fault(status, reason, "step")
        with self._out:
            cmd = fault_command(status, reason)
            rec = filter_record_msg(self.robot, stamp, self._rec.seq, self.variant, cmd, 0.0)
            self._rec.put(rec)
            self._cmd.put(self._twist(stamp, 0.0, 0.0))

    def flush(self, timeout: float = 10.0) -> bool:
        """Wait until the controller has answered what was handed to it; False on timeout."""
        return self._idle.wait(timeout)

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
        try:
            wait = WATCHDOG_MIN_WAIT
            while not self.stop.wait(wait):
                with self._lock:
                    self._watchdog()
                    wait = self._watchdog_wait()
        finally:
            self.close()

    def _watchdog_wait(self) -> float:
        """Seconds until the watchdog has something to check (at least
        :data:`WATCHDOG_MIN_WAIT`): the earliest deadline of the step in progress, the
        waiting pose and the world's silence. What starts later (a step, a pose, a silence)
        cannot be due sooner than the shortest of the three timeouts from now, so that is
        the longest wait: a lockstep run no longer wakes every agent 20 times per wall
        second whatever its pace."""
        now = time.monotonic()
        due = now + min(self.step_deadline, self.input_wait, self.world_timeout)
        with self._state:
            busy = None if self._hung else self._busy
        if busy is not None:
            due = min(due, busy[1] + self.step_deadline)
        if self._pose_msg is not None:
            due = min(due, self._pose_since + self.input_wait)
        if not self._world_missing:
            due = min(due, self._last_pose_wall + self.world_timeout)
        return max(WATCHDOG_MIN_WAIT, due - now)

    def close(self) -> None:
        """Stop the controller's thread (after the step it may be in)."""
        self.stop.set()
        self._jobs.put(None)

    def _watchdog(self) -> None:
        now = time.monotonic()
        with self._state:
            busy = self._busy
            late = busy is not None and not self._hung and now - busy[1] > self.step_deadline
            if late:
                self._hung = True
        if late:
            self._answer_fault(
                busy[0], "controller_timeout", f"step() took longer than {self.step_deadline} s"
            )
        if self._pose_msg is not None and now - self._pose_since > self.input_wait:
            self._try_answer(force=True)
        if not self._world_missing and now - self._last_pose_wall > self.world_timeout:
            self._world_missing = True
            # Whatever drives this robot (a bridged ROS 2 base, say) must not keep going.
            with self._out:
                self._cmd.put(self._twist(self._last_stamp, 0.0, 0.0))
            self._say_once("world", f"no pose for {self.world_timeout} s; waiting for a world")
            self._warned.discard("world")


def _parse_goal(text: str) -> tuple[float, float]:
    try:
        x, y = (float(c) for c in text.split(","))
    except ValueError:
        raise argparse.ArgumentTypeError(f"--goal must be X,Y in metres, got {text!r}") from None
    return (x, y)


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("--robot", required=True, help="robot name ([a-z0-9_]+)")
    parser.add_argument("--scenario", help="take filter parameters and LiDAR set-up from here")
    parser.add_argument(
        "--variant",
        help="controller: a built-in (ce-cbf, ce-cbf-paper, circulation, cbf-qp), "
        "module.path:ClassName, or an entry point of zencbf.controllers (overrides the scenario)",
    )
    registry.add_set_argument(parser, scope="this robot")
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
    parser.add_argument(
        "--step-deadline",
        type=float,
        default=1.0,
        help="seconds a controller step may take before its robot gets zero (default 1.0)",
    )
    add_zenoh_arguments(parser)


@dataclass(frozen=True)
class AgentSetup:
    """What the command line and the scenario say about one agent."""

    variant: str
    params: dict[str, Any]
    rays: int
    range: float
    delay: float
    robot_radius: float
    notes: tuple[str, ...] = ()
    bounds: validate.Bounds = validate.EVERYWHERE  # where goals may be


def setup_from_args(args: argparse.Namespace) -> AgentSetup:
    """The controller, its parameters and the LiDAR (rays, range m, delay s) of this agent.

    Raises:
        ControllerError: the controller cannot be found or built with its parameters.
        ValueError, KeyError: a bad scenario or robot name.
    """
    from schemas.scenario import load_scenario

    table: dict[str, Any] = {}
    rays, rng, delay, bounds = 360, 0.5, 0.0, validate.EVERYWHERE
    if args.scenario:
        sc = load_scenario(args.scenario)
        table = sc.robot_params(args.robot)
        rays, rng, delay = sc.lidar.rays, sc.lidar.range, sc.lidar.delay
        bounds = sc.bounds()
    selected, notes = registry.select(
        {args.robot: table}, variant=args.variant, sets=dict(args.set)
    )
    variant, params = registry.split_filter_table(selected[args.robot])
    if args.scenario:  # the robot's own turn-rate limit, for a controller that takes it
        params = registry.with_platform(variant, params, sc.robot_actuator(args.robot))
    registry.resolve(variant).check(params)
    return AgentSetup(
        variant=variant,
        params=params,
        rays=args.rays if args.rays is not None else rays,
        range=args.range if args.range is not None else rng,
        delay=args.scan_delay if args.scan_delay is not None else delay,
        robot_radius=ROBOT_RADIUS,
        notes=tuple(notes),
        bounds=bounds,
    )


def main(args: argparse.Namespace) -> int:
    try:
        keys.validate_robot_name(args.robot)
        setup = setup_from_args(args)
        controller = registry.build(setup.variant, setup.params)
        wire = wire_from_args(args)
    except (ControllerError, ValueError, KeyError) as exc:
        print(f"error: {exc}", file=sys.stderr)
        return 2
    except Exception as exc:  # a plug-in's constructor may raise anything
        print(f"error: controller {args.variant!r} failed to build: {exc!r}", file=sys.stderr)
        return 2
    for note in setup.notes:
        print(f"agent {args.robot}: note: {note}", file=sys.stderr)
    stop = threading.Event()
    for sig in (signal.SIGINT, signal.SIGTERM):
        signal.signal(sig, lambda *_: stop.set())
    # An agent has one link, to its router: one receiving worker serves it, and a second
    # only adds wake-ups (Zenoh's default is two). Read when Zenoh starts its runtime,
    # below; a ZENOH_RUNTIME the user set wins.
    os.environ.setdefault("ZENOH_RUNTIME", AGENT_ZENOH_RUNTIME)
    with zenoh.open(config_from_args(args)) as session:
        node = AgentNode(
            session,
            args.robot,
            controller,
            variant=setup.variant,
            prefix=args.prefix,
            rays=setup.rays,
            max_range=setup.range,
            robot_radius=setup.robot_radius,
            goal=args.goal,
            world_timeout=args.world_timeout,
            scan_delay=setup.delay,
            step_deadline=args.step_deadline,
            stop=stop,
            bounds=setup.bounds,
            wire=wire,
        )
        # What start-up made lives as long as the process: the collector need not look at it
        # again (its full passes over numpy, zenoh and osqp objects cost steps).
        gc.collect()
        gc.freeze()
        node.run()
    return 0
