"""ORCA on a scenario, as an *oracle* baseline for the suite (``zencbf suite --baseline orca``).

:func:`run_orca` drives a scenario's robots with ORCA (optimal reciprocal collision
avoidance; RVO2 through the ``pyrvo`` package, ``pip install 'zencbf[baseline]'``):
holonomic discs of the robots' radius, each moving at the velocity ORCA picks closest
to its preferred one (straight to its goal at ``max_speed``, slowing to stop on it).

It is an oracle, not a competitor on equal terms: every robot knows the exact
position and velocity of every other robot and the exact map, and it drives
holonomically (no heading, no LiDAR, no latency). The robots of the stack see only
their own LiDAR and drive as unicycles. What it is for: how quickly the scenes can be
crossed at the same speed limit by a well-known method that sees everything.

Defaults: ``max_speed`` 0.2 m/s (the circle inside the filter's input box of half-width
0.2 m/s), time horizon 5 s against robots and 5 s against obstacles, the nearest 10
robots within 1 m (10 robot radii) as neighbours: the proportions of RVO2's own circle
example (radius 1.5, ``neighborDist`` 15, ``maxNeighbors`` 10). ORCA is sensitive to
them: with every robot a neighbour (100 m) swap-8 seed 1 jams at the centre, with 1 m it
clears in 11.4 s. No random perturbation of the preferred velocities (RVO2's blocks
example adds one against exact symmetry): runs are deterministic, and an exactly
symmetric scene may jam. Obstacles: polygons as they are, wall segments as
two-vertex obstacles, discs as circumscribed 24-gons. Motion is pyrvo's own
integration (``p += v dt``), at the scenario's ``dt``.

Robots whose controller is part of the scene (``part_of_scene``, e.g. the traffic
family's :class:`agents.traffic.NonReacting`) stay blind under ORCA too: they have no
neighbours (``maxNeighbors`` 0) and drive at their own ``speed``; the others treat them
as ORCA does every agent (as if they took half of each avoidance).

Outcome, in the suite's terms: a robot *reached* its goal when its centre came within
:data:`world.sim.GOAL_TOLERANCE` (0.05 m) of it; *contacts* count the starts of
overlaps (robot-robot per pair, robot-obstacle), from exact geometry every tick;
*makespan* is the time the last robot reached its goal (None when one did not); the
run *succeeds* when every robot reached its goal without contact.
"""

from __future__ import annotations

import math
import time
from typing import Any

import numpy as np

from schemas.robot import ROBOT_RADIUS
from schemas.scenario import Circle, Polygon, Scenario, Segment
from world.lidar import segment_distances
from world.sim import GOAL_TOLERANCE

#: ORCA defaults of the baseline (m/s, s, s, m, robots).
MAX_SPEED, TIME_HORIZON, TIME_HORIZON_OBST, NEIGHBOR_DIST = 0.2, 5.0, 5.0, 1.0
MAX_NEIGHBORS = 10
#: Vertices of the polygon standing in for a disc obstacle (circumscribed).
DISC_VERTICES = 24
#: An overlap deeper than this (m) counts as a contact (float noise on touching does not).
CONTACT_DEPTH = 1e-6


class BaselineError(RuntimeError):
    """The ORCA baseline cannot run (e.g. pyrvo is not installed)."""


def _pyrvo() -> Any:
    try:
        import pyrvo
    except ImportError:
        raise BaselineError(
            "the ORCA baseline needs the pyrvo package: pip install 'zencbf[baseline]' "
            "(or pip install pyrvo)"
        ) from None
    return pyrvo


def _ccw(vertices: list[tuple[float, float]]) -> list[tuple[float, float]]:
    """``vertices`` in counter-clockwise order (what RVO2 expects of a solid polygon)."""
    area = sum(
        x0 * y1 - x1 * y0
        for (x0, y0), (x1, y1) in zip(vertices, vertices[1:] + vertices[:1], strict=True)
    )
    return vertices if area > 0 else vertices[::-1]


def _obstacles(scenario: Scenario) -> list[list[tuple[float, float]]]:
    """Every obstacle of ``scenario`` as an RVO2 vertex list."""
    out = []
    for o in scenario.obstacles:
        if isinstance(o, Polygon):
            out.append(_ccw([(float(x), float(y)) for x, y in o.vertices]))
        elif isinstance(o, Circle):
            r = o.radius / math.cos(math.pi / DISC_VERTICES)  # circumscribed
            cx, cy = o.center
            out.append(
                [
                    (
                        cx + r * math.cos(2 * math.pi * k / DISC_VERTICES),
                        cy + r * math.sin(2 * math.pi * k / DISC_VERTICES),
                    )
                    for k in range(DISC_VERTICES)
                ]
            )
        elif isinstance(o, Segment):
            out.append([tuple(map(float, o.a)), tuple(map(float, o.b))])
    return out


def run_orca(
    scenario: Scenario,
    *,
    max_speed: float = MAX_SPEED,
    time_horizon: float = TIME_HORIZON,
    time_horizon_obst: float = TIME_HORIZON_OBST,
    neighbor_dist: float = NEIGHBOR_DIST,
    max_neighbors: int = MAX_NEIGHBORS,
) -> dict[str, Any]:
    """Run ``scenario`` with ORCA (see the module docstring); return its summary.

    Returns a JSON-ready dict: ``success``, ``makespan`` (s or None), ``contacts``,
    ``min_clearance`` (m), ``sim_s``, ``wall_s``, ``reached`` (robots at their goal),
    ``robots`` (per robot ``name``, ``reached``, ``t_reach``), and the ORCA parameters.

    Raises:
        BaselineError: pyrvo is missing.

    Long on purpose: one simulation loop, step for step beside
    :func:`tools.launch.local.run_local`'s.
    """
    pyrvo = _pyrvo()
    t0 = time.monotonic()
    n, dt = len(scenario.robots), scenario.dt
    sim = pyrvo.RVOSimulator(
        dt, neighbor_dist, max_neighbors, time_horizon, time_horizon_obst, ROBOT_RADIUS, max_speed
    )
    for verts in _obstacles(scenario):
        sim.add_obstacle([(x, y) for x, y in verts])
    sim.process_obstacles()
    speeds = []
    for i, r in enumerate(scenario.robots):
        sim.add_agent((float(r.start[0]), float(r.start[1])))
        speeds.append(max_speed)
        blind = _non_reacting_speed(scenario, r.name)
        if blind is not None:
            sim.set_agent_max_neighbors(i, 0)
            sim.set_agent_max_speed(i, blind)
            speeds[i] = blind
    goals = np.array([r.goal for r in scenario.robots], dtype=float).reshape(n, 2)
    segs, discs = scenario.segments(), scenario.circles()
    t_reach: list[float | None] = [None] * n
    touching = np.zeros((n, n + 1), dtype=bool)  # robot pairs, and column n: any obstacle
    contacts, min_clear, tick = 0, math.inf, 0
    pos = np.array([r.start[:2] for r in scenario.robots], dtype=float).reshape(n, 2)
    while tick < scenario.ticks:
        for i in range(n):
            gap = goals[i] - pos[i]
            dist = math.hypot(*gap)
            speed = min(speeds[i], dist / dt)
            pref = gap / dist * speed if dist > 0 else gap
            sim.set_agent_pref_velocity(i, (float(pref[0]), float(pref[1])))
        sim.do_step()
        tick += 1
        t = round(tick * dt, 12)
        pos = np.array([sim.get_agent_position(i).to_tuple() for i in range(n)])
        clear, now = _clearances(pos, segs, discs)
        min_clear = min(min_clear, float(clear.min()) if clear.size else math.inf)
        contacts += int((now & ~touching).sum())
        touching = now
        for i in np.flatnonzero(np.hypot(*(pos - goals).T) <= GOAL_TOLERANCE):
            if t_reach[i] is None:
                t_reach[i] = t
        if all(x is not None for x in t_reach):
            break
    reached = sum(x is not None for x in t_reach)
    makespan = max(t_reach) if reached == n else None  # type: ignore[type-var]
    return {
        "baseline": "orca",
        "success": reached == n and contacts == 0,
        "makespan": makespan,
        "reached": reached,
        "robots_n": n,
        "contacts": contacts,
        "min_clearance": min_clear,
        "sim_s": round(tick * dt, 9),
        "wall_s": time.monotonic() - t0,
        "robots": [
            {"name": r.name, "reached": t_reach[i] is not None, "t_reach": t_reach[i]}
            for i, r in enumerate(scenario.robots)
        ],
        "params": {
            "max_speed": max_speed,
            "time_horizon": time_horizon,
            "time_horizon_obst": time_horizon_obst,
            "neighbor_dist": neighbor_dist,
            "max_neighbors": max_neighbors,
            "radius": ROBOT_RADIUS,
        },
    }


def _non_reacting_speed(scenario: Scenario, robot: str) -> float | None:
    """The speed (m/s) of a robot whose controller is part of the scene, else None."""
    from agents import registry

    name, params = registry.split_filter_table(scenario.robot_params(robot))
    try:
        spec = registry.resolve(name)
    except registry.ControllerError:
        return None
    if not getattr(spec.factory, "part_of_scene", False):
        return None
    return float(params.get("speed", spec.parameters.get("speed", MAX_SPEED)))


def _clearances(
    pos: np.ndarray, segs: np.ndarray, discs: np.ndarray
) -> tuple[np.ndarray, np.ndarray]:
    """(n,) clearance (m) of every robot at ``pos`` (n, 2), and (n, n + 1) overlaps:
    robot pairs (symmetric, counted once via the upper triangle) and any obstacle."""
    n = pos.shape[0]
    best = np.full(n, math.inf)
    over = np.zeros((n, n + 1), dtype=bool)
    if segs.size:
        d = segment_distances(pos, segs).min(axis=1) - ROBOT_RADIUS
        best = np.minimum(best, d)
        over[:, n] |= d < -CONTACT_DEPTH
    if discs.size:
        d = (
            np.hypot(pos[:, None, 0] - discs[None, :, 0], pos[:, None, 1] - discs[None, :, 1])
            - discs[None, :, 2]
        ).min(axis=1) - ROBOT_RADIUS
        best = np.minimum(best, d)
        over[:, n] |= d < -CONTACT_DEPTH
    if n > 1:
        d = np.hypot(pos[:, None, 0] - pos[None, :, 0], pos[:, None, 1] - pos[None, :, 1])
        d -= 2 * ROBOT_RADIUS
        np.fill_diagonal(d, math.inf)
        best = np.minimum(best, d.min(axis=1))
        over[:, :n] = np.triu(d < -CONTACT_DEPTH, 1)
    return best, over
