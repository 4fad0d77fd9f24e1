"""Run a scenario in one process, without Zenoh: the same physics, LiDAR and controllers.

:func:`run_local` is the fast loop for iterating on a controller: it steps
:class:`world.sim.Sim` and one controller per robot exactly as the lockstep world and
its agent processes do, and returns the world's summary (:func:`world.outcome.run_summary`,
the same keys as ``zencbf run --summary``). What each robot sees is what its agent would
be handed: the pose as it reads back from the wire, the newest scan published by then
(``[lidar] period`` and ``delay`` included) with the pose it was taken from, and its goal.

>>> from schemas.scenario import load_scenario
>>> summary = run_local(load_scenario("headon2"))
>>> summary["success"], summary["clock"]
(True, 'in-process')

Differences from the stack, on purpose: no network, so no lost or late messages and no
``timeouts``; a controller step that hangs hangs this process (the agent process
answers it with zero after ``--step-deadline``); ``scan_to_command`` holds the
controllers' own step times.
"""

from __future__ import annotations

import math
import time
from collections import deque
from collections.abc import Callable, Mapping
from typing import Any

import numpy as np

from agents import registry
from agents.controller import (
    Command,
    Controller,
    Observation,
    label,
    pair,
    ray_angles,
    real,
)
from agents.guard import guarded_step
from agents.node import POSE_HISTORY
from agents.standstill import robot_seed
from schemas.helpers import yaw_from_quaternion
from schemas.messages import Time
from schemas.robot import ROBOT_RADIUS
from schemas.scenario import Scenario
from world import outcome
from world.sim import Sim

#: ``on_step(tick, robot, observation, command)``, called after every controller step
StepHook = Callable[[int, str, Observation, Command], None]


def _wire_pose(x: float, y: float, theta: float) -> tuple[float, float, float]:
    """The pose as an agent reads it back from a ``PoseStamped`` (yaw via the quaternion)."""
    half = 0.5 * theta
    return (x, y, yaw_from_quaternion(0.0, 0.0, math.sin(half), math.cos(half)))


def _ns(t: Time) -> int:
    return t.sec * 1_000_000_000 + t.nanosec


def build_controllers(scenario: Scenario) -> dict[str, tuple[str, Controller]]:
    """Robot -> (controller name, a new controller) from the scenario's filter tables.

    Raises:
        agents.controller.ControllerError: a controller cannot be found or built.
    """
    out = {}
    for name in scenario.robot_names():
        variant, params = registry.split_filter_table(scenario.robot_params(name))
        params = registry.with_platform(variant, params, scenario.robot_actuator(name))
        out[name] = (variant, registry.build(variant, params))
    return out


class _Agent:
    """What one robot's agent process keeps between poses: its scan, where it was taken,
    recent poses and the previous stamp (:class:`agents.node.AgentNode`, without Zenoh)."""

    def __init__(self) -> None:
        self.scan: np.ndarray | None = None
        self.scan_ns: int | None = None
        self.scan_pose: tuple[float, float, float] | None = None
        self.history: dict[int, tuple[float, float, float]] = {}
        self.prev_ns: int | None = None

    def take_scan(self, ranges: np.ndarray, captured_ns: int) -> None:
        self.scan, self.scan_ns, self.scan_pose = ranges, captured_ns, None

    def observe(
        self, t_ns: int, pose: tuple[float, float, float], goal: tuple[float, float], lidar: Any
    ) -> Observation | None:
        """The observation the agent hands its controller for the pose at ``t_ns``; None
        while the first scan is still on its way (the agent then sends zero)."""
        self.history[t_ns] = pose
        if self.scan is None:
            return None
        if self.scan_pose is None:
            self.scan_pose = self.history.get(self.scan_ns, pose)
        if len(self.history) > POSE_HISTORY:
            del self.history[next(iter(self.history))]
        dt = 0.0 if self.prev_ns is None else (t_ns - self.prev_ns) * 1e-9
        self.prev_ns = t_ns
        return Observation(
            stamp=t_ns * 1e-9,
            dt=dt,
            pose=pose,
            goal=goal,
            ranges=self.scan,
            angles=lidar.angles,
            range_max=lidar.range,
            robot_radius=ROBOT_RADIUS,
            scan_pose=self.scan_pose,
            scan_stamp=self.scan_ns * 1e-9,
        )


class _Lidar:
    """The scans of every robot as the world publishes them: captured every
    ``scan_every`` ticks, delivered ``scan_delay_ticks`` later, read-only."""

    def __init__(self, scenario: Scenario) -> None:
        self.scenario = scenario
        self.range = scenario.lidar.range
        self.angles = ray_angles(scenario.lidar.rays)
        self._queue: deque[tuple[int, int, np.ndarray]] = deque()  # (due tick, ns, scans)

    def due(self, sim: Sim, t_ns: int) -> list[tuple[int, np.ndarray]]:
        """Capture this tick's scans if one is due; return those delivered now."""
        sc = self.scenario
        if sim.tick % sc.scan_every == 0:
            captured = sim.scans().copy()
            captured.flags.writeable = False  # the agent's scan is read-only too
            self._queue.append((sim.tick + sc.scan_delay_ticks, t_ns, captured))
        out = []
        while self._queue and self._queue[0][0] <= sim.tick:
            _, ns, scans = self._queue.popleft()
            out.append((ns, scans))
        return out


def run_local(
    scenario: Scenario,
    *,
    controllers: Mapping[str, Controller] | None = None,
    seeds: Mapping[str, int] | None = None,
    stop_at_goal: bool = True,
    on_step: StepHook | None = None,
) -> dict[str, Any]:
    """Run ``scenario`` to its end in this process; return the world's summary.

    Args:
        scenario: what to run; each robot's controller and parameters come from its
            filter table (use :func:`tools.launch.controllers.with_controllers` to override).
        controllers: robot -> controller to use instead (its name in the summary is the
            table's ``variant``).
        seeds: robot -> seed for ``reset(seed=...)``; default
            :func:`agents.standstill.robot_seed` of the name, as in the agent process.
        stop_at_goal: end when every robot reached its goal (as ``zencbf world`` does).
        on_step: called after every controller step (e.g. to keep the commands).

    Long on purpose: the world's tick and its agents' steps, in the order the stack runs them.
    """
    t0 = time.monotonic()
    sim = Sim(scenario)
    names = scenario.robot_names()
    built = build_controllers(scenario)
    ctrl = {n: (controllers or {}).get(n, built[n][1]) for n in names}
    for n in names:
        ctrl[n].reset(seed=(seeds or {}).get(n, robot_seed(n)))
    books = {n: outcome.RobotBook(variant=built[n][0]) for n in names}
    stall = outcome.StallWatch(len(names), scenario.dt)
    stall.push(sim.poses()[:, :2])
    lidar, agents = _Lidar(scenario), [_Agent() for _ in names]
    events: list[dict] = [{"t": 0.0, "kind": "run_started", "robot": "", "other": ""}]
    step_s: list[float] = []
    commands = np.zeros((len(names), 2))
    loop0 = time.monotonic()
    while sim.tick < scenario.ticks:
        stamp = Time.from_sec(sim.time)
        t_ns = _ns(stamp)
        delivered = lidar.due(sim, t_ns)
        goals, reached = sim.goals(), sim.reached_times()
        commands[:] = 0.0
        for i, (x, y, th) in enumerate(sim.poses().tolist()):
            for captured_ns, scans in delivered:
                agents[i].take_scan(scans[i], captured_ns)
            goal = (float(goals[i, 0]), float(goals[i, 1]))
            obs = agents[i].observe(t_ns, _wire_pose(x, y, th), goal, lidar)
            if obs is None:
                continue
            s0 = time.perf_counter()
            cmd, _fault = guarded_step(ctrl[names[i]], obs)
            step_s.append(time.perf_counter() - s0)
            commands[i] = (cmd.v, cmd.omega)
            _book(books[names[i]], obs.stamp, cmd, scenario.dt, reached[i])
            if on_step is not None:
                on_step(sim.tick, names[i], obs, cmd)
        for i, n in enumerate(names):
            books[n].add_command(
                t=sim.time,
                v=float(commands[i, 0]),
                omega=float(commands[i, 1]),
                period=scenario.dt,
                reached_at=None if math.isnan(reached[i]) else float(reached[i]),
            )
        info = sim.step(commands)
        events += _step_events(sim, info, names, stall, books)
        if stop_at_goal and sim.all_reached():
            break
    loop_s = time.monotonic() - loop0
    return outcome.run_summary(
        scenario_name=scenario.name,
        expect=scenario.expect,
        robots=outcome.sim_robot_summaries(sim, books, stall.moved()),
        contacts=sim.summary()["contacts"],
        sim_s=sim.time,
        ticks=sim.tick,
        clock="in-process",
        wall_s=time.monotonic() - t0,
        loop_s=loop_s,
        latency_s=step_s,
        events=events,
    )


def _book(book: outcome.RobotBook, stamp: float, cmd: Command, dt: float, reached: float) -> None:
    """The record of one step, as the world books the FilterRecord it receives."""
    book.add_record(
        stamp=stamp,
        variant=book.variant,
        hold=bool(cmd.hold),
        k_sts=real(cmd.k_sts),
        speed=_norm(cmd.u),
        nominal_speed=_norm(cmd.u_nom),
        status=str(cmd.status),
        period=dt,
        reached_at=None if math.isnan(reached) else float(reached),
        mode=label(cmd.mode),
    )


def _step_events(
    sim: Sim,
    info: Any,
    names: list[str],
    stall: outcome.StallWatch,
    books: Mapping[str, outcome.RobotBook],
) -> list[dict]:
    """The step's contact and goal events, then the stall check as the world makes it."""
    events = [
        {"t": ev.time, "kind": ev.kind, "robot": names[ev.robot], "other": ev.other}
        for ev in info.events
    ]
    reached = [None if math.isnan(r) else float(r) for r in sim.reached_times()]
    stalled = outcome.watch_tick(
        stall, [books[n] for n in names], sim.poses()[:, :2], sim.time, reached
    )
    events += [
        {"t": sim.time, "kind": "deadlock", "robot": names[i], "other": ""} for i, _ in stalled
    ]
    return events


def _norm(xy: Any) -> float:
    """|xy| (m/s) of a diagnostic input; NaN when absent."""
    return math.hypot(*pair(xy))
