"""Run a scenario in one process, without Zenoh: the same physics, LiDAR and controllers.

:func:`run_local` is the fast loop for iterating on a controller: it steps
:class:`world.sim.Sim` and one controller per robot exactly as the lockstep world and
its agent processes do, and returns the world's summary (:func:`world.outcome.run_summary`,
the same keys as ``zencbf run --summary``). What each robot sees is what its agent would
be handed: the pose as it reads back from the wire, the newest scan published by then
(``[lidar] period`` and ``delay`` included) with the pose it was taken from, and its goal.

>>> from world.scenario import load_scenario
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
from agents.controller import Command, Controller, Observation, ray_angles
from agents.guard import guarded_step
from agents.standstill import robot_seed
from schemas.helpers import yaw_from_quaternion
from schemas.messages import Time
from world import outcome
from world.scenario import ROBOT_RADIUS, Scenario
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
        out[name] = (variant, registry.build(variant, params))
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
            filter table (use :func:`tools.controllers.with_controllers` to override).
        controllers: robot -> controller to use instead (its name in the summary is the
            table's ``variant``).
        seeds: robot -> seed for ``reset(seed=...)``; default
            :func:`agents.standstill.robot_seed` of the name, as in the agent process.
        stop_at_goal: end when every robot reached its goal (as ``zencbf world`` does).
        on_step: called after every controller step (e.g. to keep the commands).
    """
    t0 = time.monotonic()
    sim = Sim(scenario)
    names = scenario.robot_names()
    built = build_controllers(scenario)
    variants = {n: built[n][0] for n in names}
    ctrl = {n: (controllers or {}).get(n, built[n][1]) for n in names}
    for n in names:
        ctrl[n].reset(seed=(seeds or {}).get(n, robot_seed(n)))
    books = {n: outcome.RobotBook() for n in names}
    stall = outcome.StallWatch(len(names), scenario.dt)
    stall.push(sim.poses()[:, :2])
    lidar = scenario.lidar
    angles = ray_angles(lidar.rays)
    queue: deque[tuple[int, int, np.ndarray]] = deque()  # (due tick, capture ns, scans)
    scan: list[np.ndarray | None] = [None] * len(names)
    scan_ns: list[int | None] = [None] * len(names)
    scan_pose: list[tuple[float, float, float] | None] = [None] * len(names)
    history: list[dict[int, tuple[float, float, float]]] = [{} for _ in names]
    prev_ns: list[int | None] = [None] * len(names)
    events: list[dict] = [{"t": 0.0, "kind": "run_started", "robot": "", "other": ""}]
    step_s: list[float] = []
    commands = np.zeros((len(names), 2))
    loop0 = time.monotonic()
    while sim.tick < scenario.ticks:
        stamp = Time.from_sec(sim.time)
        t_ns = _ns(stamp)
        if sim.tick % scenario.scan_every == 0:
            captured = sim.scans().copy()
            captured.flags.writeable = False  # the agent's scan is read-only too
            queue.append((sim.tick + scenario.scan_delay_ticks, _ns(stamp), captured))
        delivered = []
        while queue and queue[0][0] <= sim.tick:
            delivered.append(queue.popleft())
        goals = sim.goals()
        reached = sim.reached_times()
        commands[:] = 0.0
        for i, (x, y, th) in enumerate(sim.poses().tolist()):
            n = names[i]
            for _, captured_ns, scans in delivered:
                scan[i], scan_ns[i], scan_pose[i] = scans[i], captured_ns, None
            pose = _wire_pose(x, y, th)
            history[i][t_ns] = pose
            if scan[i] is None:  # the first scan is still on its way: the agent sends zero
                continue
            if scan_pose[i] is None:
                scan_pose[i] = history[i].get(scan_ns[i], pose)
            if len(history[i]) > 256:
                del history[i][next(iter(history[i]))]
            dt = 0.0 if prev_ns[i] is None else (t_ns - prev_ns[i]) * 1e-9
            prev_ns[i] = t_ns
            obs = Observation(
                stamp=t_ns * 1e-9,
                dt=dt,
                pose=pose,
                goal=(float(goals[i, 0]), float(goals[i, 1])),
                ranges=scan[i],
                angles=angles,
                range_max=lidar.range,
                robot_radius=ROBOT_RADIUS,
                scan_pose=scan_pose[i],
                scan_stamp=scan_ns[i] * 1e-9,
            )
            s0 = time.perf_counter()
            cmd, _fault = guarded_step(ctrl[n], obs)
            step_s.append(time.perf_counter() - s0)
            commands[i] = (cmd.v, cmd.omega)
            u, u_nom = _norm(cmd.u), _norm(cmd.u_nom)
            books[n].add_record(
                stamp=stamp.sec + stamp.nanosec * 1e-9,
                variant=variants[n],
                hold=bool(cmd.hold),
                k_sts=_real(cmd.k_sts),
                speed=u,
                nominal_speed=u_nom,
                status=str(cmd.status),
                period=scenario.dt,
                reached_at=None if math.isnan(reached[i]) else float(reached[i]),
            )
            if on_step is not None:
                on_step(sim.tick, n, obs, cmd)
        for i, n in enumerate(names):
            books[n].add_command(
                t=sim.time,
                v=float(commands[i, 0]),
                omega=float(commands[i, 1]),
                period=scenario.dt,
                reached_at=None if math.isnan(reached[i]) else float(reached[i]),
            )
        info = sim.step(commands)
        stall.push(sim.poses()[:, :2])
        moved = stall.moved()
        for ev in info.events:
            events.append(
                {"t": ev.time, "kind": ev.kind, "robot": names[ev.robot], "other": ev.other}
            )
        if moved is not None:
            now_reached = sim.reached_times()
            for i in np.flatnonzero(outcome.still_mask(moved)):
                at = None if math.isnan(now_reached[i]) else float(now_reached[i])
                if books[names[i]].watch(sim.time, moved[i], at):
                    events.append(
                        {"t": sim.time, "kind": "deadlock", "robot": names[i], "other": ""}
                    )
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


def _real(x: Any) -> float:
    try:
        return float(x)
    except (TypeError, ValueError):
        return math.nan


def _norm(xy: Any) -> float:
    """|xy| (m/s) of a diagnostic input; NaN when absent."""
    try:
        a, b = (float(c) for c in xy)
    except (TypeError, ValueError):
        return math.nan
    return math.hypot(a, b)
