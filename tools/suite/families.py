"""Scenario families of the deadlock benchmark suite (``zencbf suite``).

A *family* is a deterministic generator ``seed -> Scenario``: the same family and
seed always give the same scenario (byte-identical TOML). Every generated
scenario is validated (:func:`placement_problems`); a candidate that fails is
thrown away and the generator draws again from the next *sub-seed*
(``numpy.random.default_rng([family key, seed, attempt])``), so validation never
makes a family non-deterministic.

Families (see docs/suite.md for the geometry and the reasons behind the numbers):

* ``swap-N`` (N = 2, 4, 6, 8, 12, 16, 24, 32): N robots on a circle of radius
  ``max(0.75, 0.55 N / (2 pi))`` m swap to the antipodes; seed 0 exactly
  symmetric (``swap-4`` seed 0 is the paper's swap), seeds >= 1 perturb each start
  by up to 0.02 m and 0.02 rad.
* ``corridor-headon``: the built-in ``corridor`` (1.1 m), seeds >= 1 shifted a little.
* ``doorway``: two rooms joined by a door gap in a wall, one robot each way.
* ``nonconvex-paper``: the paper's trap (built-in ``nonconvex``), seeds >= 1 with the
  start moved by up to 0.02 m and 0.02 rad.
* ``trap-random``: one robot, a random U, C or L between start and goal
  (shape ``U, C, L`` by ``seed % 3``).
* ``mixed``: a few random discs and boxes inside a ring; 4-6 robots cross it.
* ``room-crowd``: a walled room (3.6-4.4 x 3.0-3.6 m) with 2-4 pillars; 8-12 robots
  from random starts to random goals >= 1.5 m away.
* ``door-queue``: two rooms joined by one 0.8-1.0 m door; 2-3 robots on each side all
  change rooms, so they queue at the door from both sides.
* ``intersection``: two 1.1-1.4 m corridors crossing at right angles; a robot from the
  end of each arm (3 or 4 arms) drives to the end of the opposite arm.
* ``pillar-swap``: 4-8 robots swap to the antipodes around a central pillar
  (radius 0.25-0.45 m); seed 0 is six robots, exactly symmetric.
* ``traffic``: one robot (``tb0``, the controller under test) crosses 3-4 lanes of
  non-reacting robots (``car0``..., :class:`agents.traffic.NonReacting`, 0.1 m/s,
  blind; ``--variants`` leaves them alone) that cross its way at different times.

Units: metres, seconds, radians. Parameter sets: the paper's ``moving`` set for
every scene with several robots, the ``static`` set for one robot among static
obstacles (docs/algorithm.md section 9; :meth:`agents.params.FilterParams.preset`).
"""

from __future__ import annotations

import dataclasses
import math
import zlib
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np

from schemas.scenario import (
    Circle,
    Expect,
    LidarConfig,
    Obstacle,
    Polygon,
    RobotSpec,
    Scenario,
    ScenarioError,
    Segment,
    load_scenario,
    parse_scenario,
    scenario_to_toml,
)
from tools.launch.scenario_gen import filter_table, swap_places

#: Circle-swap sizes of the suite.
SWAP_SIZES: tuple[int, ...] = (2, 4, 6, 8, 12, 16, 24, 32)
#: Arc length (m) between neighbouring starts of a swap once the circle grows.
SWAP_SPACING = 0.55
#: Smallest swap radius (m): the paper's four-robot swap.
SWAP_MIN_RADIUS = 0.75
#: Perturbation of seeds >= 1: start position (m, radius of a disc) and heading (rad).
PERTURB_XY = 0.02
PERTURB_HEADING = 0.02

#: A start's centre at least this far (m) from every obstacle.
START_CLEARANCE = 0.3
#: A goal at least this far (m) from every obstacle: with the moving set a robot keeps
#: h >= c about 0.3 m from a wall, so a goal closer than that is not reachable.
GOAL_CLEARANCE = 0.35
#: Starts (and goals) of two robots at least this far apart (m).
MIN_SEPARATION = 0.45
#: Draws tried before a generator gives up (it never should).
MAX_ATTEMPTS = 200

#: The filter keys a generated scenario writes (the rest keep their defaults).


class FamilyError(ValueError):
    """An unknown family name, or a generator that found no valid scenario."""


def swap_radius(n: int) -> float:
    """Radius (m) of the ``n``-robot swap: ``max(0.75, 0.55 n / (2 pi))``."""
    return max(SWAP_MIN_RADIUS, SWAP_SPACING * n / (2.0 * math.pi))


def crossing_duration(distance: float, *, least: float = 20.0) -> float:
    """Time budget (s) for a trip of ``distance`` m: 3x at 0.2 m/s, >= ``least``, 5 s steps."""
    return 5.0 * math.ceil(max(least, 3.0 * distance / 0.2) / 5.0)


# ---------------------------------------------------------------------------
# Building and checking
# ---------------------------------------------------------------------------


def build_scenario(
    *,
    name: str,
    description: str,
    duration: float,
    filter: dict[str, Any],
    obstacles: Sequence[Obstacle],
    robots: Sequence[RobotSpec],
    expect: Expect | None = None,
) -> Scenario:
    """A scenario from parts, written to TOML and parsed back (so it is validated).

    Coordinates are rounded to 1e-12 m (headings are not), so e.g. cos(pi/2) reads 0.0.

    Raises:
        ScenarioError: the parts do not make a valid scenario.
    """
    draft = Scenario(
        name=name,
        description=description,
        duration=float(duration),
        dt=0.02,
        lidar=LidarConfig(),
        filter=dict(filter),
        obstacles=tuple(_rounded_obstacle(o) for o in obstacles),
        robots=tuple(
            dataclasses.replace(
                r, start=(*_round(r.start[:2]), float(r.start[2])), goal=_round(r.goal)
            )
            for r in robots
        ),
        expect=expect or Expect(),
    )
    return parse_scenario(scenario_to_toml(draft), source=f"suite generator {name}")


def _round(values: Sequence[float]) -> tuple[float, ...]:
    return tuple(round(float(v), 12) + 0.0 for v in values)


def _rounded_obstacle(o: Obstacle) -> Obstacle:
    if isinstance(o, Polygon):
        return Polygon(vertices=tuple(_round(v) for v in o.vertices))  # type: ignore[misc]
    if isinstance(o, Circle):
        return Circle(center=_round(o.center), radius=round(o.radius, 12))  # type: ignore[arg-type]
    return Segment(a=_round(o.a), b=_round(o.b))  # type: ignore[arg-type]


def placement_problems(
    scenario: Scenario,
    *,
    start_clearance: float = START_CLEARANCE,
    goal_clearance: float = GOAL_CLEARANCE,
    separation: float = MIN_SEPARATION,
) -> list[str]:
    """What makes ``scenario`` unfit for the suite (empty when it is fit).

    Checks, beyond what :func:`schemas.scenario.parse_scenario` already does: no start
    or goal inside an obstacle, every start ``start_clearance`` m and every goal
    ``goal_clearance`` m from every obstacle, starts and goals pairwise
    ``separation`` m apart (robots at their goals must not overlap or crowd).
    """
    problems = []
    for r in scenario.robots:
        for point, least, what in (
            (r.start[:2], start_clearance, "start"),
            (r.goal, goal_clearance, "goal"),
        ):
            for k, o in enumerate(scenario.obstacles):
                if o.contains(point):
                    problems.append(f"{r.name}.{what} is inside obstacles[{k}]")
                elif (d := o.distance(point)) < least:
                    problems.append(
                        f"{r.name}.{what} is {d:.3f} m from obstacles[{k}], need {least:g} m"
                    )
    robots = scenario.robots
    for i in range(len(robots)):
        for j in range(i):
            for what, a, b in (
                ("starts", robots[i].start[:2], robots[j].start[:2]),
                ("goals", robots[i].goal, robots[j].goal),
            ):
                if (d := math.dist(a, b)) < separation:
                    problems.append(
                        f"{what} of {robots[j].name} and {robots[i].name} are {d:.3f} m apart, "
                        f"need {separation:g} m"
                    )
    return problems


# ---------------------------------------------------------------------------
# Geometry helpers
# ---------------------------------------------------------------------------


def _transform(
    points: Sequence[tuple[float, float]], angle: float, offset: tuple[float, float]
) -> tuple[tuple[float, float], ...]:
    """Rotate ``points`` by ``angle`` (rad) about the origin, then shift by ``offset``."""
    c, s = math.cos(angle), math.sin(angle)
    return tuple((offset[0] + c * x - s * y, offset[1] + s * x + c * y) for x, y in points)


def u_outline(half_width: float, depth: float, wall: float) -> list[tuple[float, float]]:
    """A U-shaped cup as a closed outline, mouth on the y axis opening towards -x.

    Outer box ``[0, depth] x [-half_width, half_width]`` (m) minus the cavity
    ``[0, depth - wall] x [-(half_width - wall), half_width - wall]``.
    """
    a, d, t = half_width, depth, wall
    return [
        (0, a),
        (d, a),
        (d, -a),
        (0, -a),
        (0, -a + t),
        (d - t, -a + t),
        (d - t, a - t),
        (0, a - t),
    ]


def c_outline(
    half_width: float, depth: float, wall: float, lip: float
) -> list[tuple[float, float]]:
    """A C-shaped cup: a U whose arms end in lips reaching ``lip`` m into the mouth.

    The paper's trap is ``c_outline(1.0, 1.1, 0.2, 0.2)`` shifted by -1 m in x
    (there the back wall is 0.2 m thick, the arms too).
    """
    a, d, t, p = half_width, depth, wall, lip
    return [
        (0, -a), (0, -a + t + p), (t, -a + t + p), (t, -a + t), (d - t, -a + t), (d - t, a - t),
        (t, a - t), (t, a - t - p), (0, a - t - p), (0, a), (d, a), (d, -a),
    ]  # fmt: skip


def l_outline(arm_x: float, arm_y: float, wall: float) -> list[tuple[float, float]]:
    """An L: arms of ``arm_x`` along +x and ``arm_y`` along +y from the corner at the origin.

    The concave side faces the +x, +y quadrant; the inner corner is ``(wall, wall)``.
    """
    a, b, t = arm_x, arm_y, wall
    return [(0, 0), (a, 0), (a, t), (t, t), (t, b), (0, b)]


def box_outline(
    center: tuple[float, float], width: float, height: float, angle: float
) -> tuple[tuple[float, float], ...]:
    """A ``width`` x ``height`` (m) rectangle about ``center``, rotated by ``angle`` (rad)."""
    w, h = width / 2.0, height / 2.0
    return _transform([(-w, -h), (w, -h), (w, h), (-w, h)], angle, center)


# ---------------------------------------------------------------------------
# The generators: (rng, seed) -> candidate scenario
# ---------------------------------------------------------------------------


def _swap_robots(rng: np.random.Generator, seed: int, n: int, radius: float) -> list[RobotSpec]:
    """The circle swap's robots (:func:`tools.launch.scenario_gen.swap_places`); seeds >= 1
    move each start by up to :data:`PERTURB_XY` m and turn it by up to
    :data:`PERTURB_HEADING` rad, drawn from ``rng``."""
    robots = []
    for k, (x, y, heading, goal) in enumerate(swap_places(n, radius)):
        dx = dy = dth = 0.0
        if seed:
            rho = PERTURB_XY * math.sqrt(rng.uniform())
            phi = rng.uniform(0.0, 2 * math.pi)
            dx, dy = rho * math.cos(phi), rho * math.sin(phi)
            dth = rng.uniform(-PERTURB_HEADING, PERTURB_HEADING)
        robots.append(RobotSpec(name=f"tb{k}", start=(x + dx, y + dy, heading + dth), goal=goal))
    return robots


def _swap(n: int) -> Callable[[np.random.Generator, int], Scenario]:
    def make(rng: np.random.Generator, seed: int) -> Scenario:
        radius = swap_radius(n)
        robots = _swap_robots(rng, seed, n, radius)
        what = "exactly symmetric" if not seed else f"perturbed (seed {seed})"
        return build_scenario(
            name=f"swap{n}_s{seed}",
            description=f"{n} robots on a circle of radius {radius:.3f} m swap, {what}",
            duration=crossing_duration(2 * radius),
            filter=filter_table("moving"),
            obstacles=(),
            robots=robots,
        )

    return make


def _clean(x: float) -> float:
    return round(x, 12) + 0.0


def _perturbed_builtin(builtin: str, family: str, *, shift_goals: bool):
    def make(rng: np.random.Generator, seed: int) -> Scenario:
        base = load_scenario(builtin)
        robots = []
        for r in base.robots:
            start, goal = r.start, r.goal
            if seed:
                rho = PERTURB_XY * math.sqrt(rng.uniform())
                phi = rng.uniform(0.0, 2 * math.pi)
                dth = rng.uniform(-PERTURB_HEADING, PERTURB_HEADING)
                start = (
                    start[0] + rho * math.cos(phi),
                    start[1] + rho * math.sin(phi),
                    start[2] + dth,
                )
                if shift_goals:
                    goal = (goal[0], goal[1] + rng.uniform(-PERTURB_XY, PERTURB_XY))
            robots.append(dataclasses.replace(r, start=start, goal=goal))
        what = f"{base.description}" + (f" (perturbed, seed {seed})" if seed else "")
        return build_scenario(
            name=f"{family.replace('-', '_')}_s{seed}",
            description=what,
            duration=base.duration,
            filter=base.filter,
            obstacles=base.obstacles,
            robots=robots,
            expect=base.expect,
        )

    return make


def _doorway(rng: np.random.Generator, seed: int) -> Scenario:
    """Two 2.2 m x 2.4 m rooms, a wall between them with one door; one robot each way."""
    half_x, half_y = 2.2, 1.2
    wall = rng.uniform(0.1, 0.2)
    door = rng.uniform(0.8, 1.1)
    door_y = rng.uniform(-0.3, 0.3)
    obstacles: list[Obstacle] = [
        Segment(a=(-half_x, -half_y), b=(half_x, -half_y)),
        Segment(a=(half_x, -half_y), b=(half_x, half_y)),
        Segment(a=(half_x, half_y), b=(-half_x, half_y)),
        Segment(a=(-half_x, half_y), b=(-half_x, -half_y)),
    ]
    t = wall / 2.0
    top, bottom = door_y + door / 2.0, door_y - door / 2.0
    obstacles.append(Polygon(vertices=((-t, top), (t, top), (t, half_y), (-t, half_y))))
    obstacles.append(Polygon(vertices=((-t, -half_y), (t, -half_y), (t, bottom), (-t, bottom))))

    def spot(side: float) -> tuple[float, float]:
        return side * rng.uniform(1.1, 1.8), rng.uniform(-0.75, 0.75)

    a_start, a_goal, b_start, b_goal = spot(-1), spot(1), spot(1), spot(-1)
    robots = [
        RobotSpec(name="tb0", start=(*a_start, rng.uniform(-0.5, 0.5)), goal=a_goal),
        RobotSpec(name="tb1", start=(*b_start, math.pi + rng.uniform(-0.5, 0.5)), goal=b_goal),
    ]
    trip = max(math.dist(a_start, a_goal), math.dist(b_start, b_goal))
    return build_scenario(
        name=f"doorway_s{seed}",
        description=f"two rooms, a {door:.2f} m door in a {wall:.2f} m wall; robots cross it",
        duration=crossing_duration(trip + 1.0, least=40.0),
        filter=filter_table("moving"),
        obstacles=obstacles,
        robots=robots,
    )


TRAP_SHAPES = ("U", "C", "L")


def _trap_random(rng: np.random.Generator, seed: int) -> Scenario:
    """One robot, one random U, C or L (``TRAP_SHAPES[seed % 3]``) across its way."""
    shape = TRAP_SHAPES[seed % 3]
    wall = rng.uniform(0.1, 0.2)
    if shape in ("U", "C"):
        half_width = rng.uniform(0.6, 1.4)
        depth = rng.uniform(0.5, 1.0)
        if shape == "U":
            local = u_outline(half_width, depth, wall)
            detail = f"U {2 * half_width:.2f} m wide, {depth:.2f} m deep"
        else:
            # The mouth stays >= 0.6 m wide, so the robot can drive into the cup.
            lip = rng.uniform(0.1, max(0.1, min(0.35, half_width - wall - 0.3)))
            local = c_outline(half_width, depth, wall, lip)
            detail = f"C {2 * half_width:.2f} m wide, {depth:.2f} m deep, lips {lip:.2f} m"
        turn = math.radians(rng.uniform(-30.0, 30.0))
        mouth = (0.0, rng.uniform(-0.15, 0.15))
        vertices = _transform(local, turn, mouth)
        start = (-rng.uniform(0.3, 0.6), 0.0)
        goal = (max(x for x, _ in vertices) + rng.uniform(0.4, 0.8), 0.0)
        detail += f", opening turned {math.degrees(turn):+.0f} deg"
        reach = half_width
    else:
        arm_x, arm_y = rng.uniform(0.6, 1.4), rng.uniform(0.6, 1.4)
        turn = rng.uniform(0.0, 2 * math.pi)
        local = l_outline(arm_x, arm_y, wall)
        # The solid corner square's centre sits on the straight line start -> goal.
        cx, cy = _transform([(wall / 2, wall / 2)], turn, (0.0, 0.0))[0]
        vertices = _transform(local, turn, (-cx, -cy + rng.uniform(-0.1, 0.1)))
        reach = max(arm_x, arm_y) + 0.45
        start, goal = (-reach, 0.0), (reach, 0.0)
        detail = f"L {arm_x:.2f} x {arm_y:.2f} m rotated {math.degrees(turn):.0f} deg"
    heading = rng.uniform(-0.1, 0.1)
    trip = math.dist(start, goal) + 2 * reach
    return build_scenario(
        name=f"trap_random_s{seed}",
        description=f"one robot, a random trap across its way: {detail}, wall {wall:.2f} m",
        duration=crossing_duration(trip, least=60.0),
        filter=filter_table("static"),
        obstacles=[Polygon(vertices=vertices)],
        robots=[RobotSpec(name="tb0", start=(*start, heading), goal=goal)],
    )


def _ring_angles(rng: np.random.Generator, n: int, radius: float) -> list[float] | None:
    """``n`` random angles whose points on the ring are >= 0.6 m apart, or None."""
    angles: list[float] = []
    for _ in range(50 * n):
        a = rng.uniform(0.0, 2 * math.pi)
        if all(2 * radius * abs(math.sin((a - b) / 2)) >= 0.6 for b in angles):
            angles.append(a)
            if len(angles) == n:
                return angles
    return None


def _mixed(rng: np.random.Generator, seed: int) -> Scenario:
    """A few random discs and boxes inside a ring; 4-6 robots cross it."""
    radius = rng.uniform(1.4, 1.8)
    n = int(rng.integers(4, 7))
    starts = _ring_angles(rng, n, radius) or []
    goals: list[float] = []
    for a in starts:
        for _ in range(50):
            g = a + math.pi + rng.uniform(-math.pi / 6, math.pi / 6)
            if all(2 * radius * abs(math.sin((g - b) / 2)) >= 0.6 for b in goals):
                goals.append(g)
                break
    robots = []
    for k, (a, g) in enumerate(zip(starts, goals, strict=False)):
        x, y = radius * math.cos(a), radius * math.sin(a)
        heading = math.atan2(-y, -x) + rng.uniform(-0.3, 0.3)
        robots.append(
            RobotSpec(
                name=f"tb{k}",
                start=(x, y, heading),
                goal=(radius * math.cos(g), radius * math.sin(g)),
            )
        )
    obstacles: list[Obstacle] = []
    centres: list[tuple[tuple[float, float], float]] = []  # (centre, bounding radius)
    for _ in range(int(rng.integers(2, 6))):
        for _ in range(50):
            rho = (radius - 0.7) * math.sqrt(rng.uniform())
            phi = rng.uniform(0.0, 2 * math.pi)
            c = (rho * math.cos(phi), rho * math.sin(phi))
            if rng.uniform() < 0.5:
                size = rng.uniform(0.1, 0.25)
                candidate: Obstacle = Circle(center=c, radius=size)
                bound = size
            else:
                w, h = rng.uniform(0.2, 0.5), rng.uniform(0.2, 0.5)
                candidate = Polygon(vertices=box_outline(c, w, h, rng.uniform(0, math.pi)))
                bound = math.hypot(w, h) / 2
            # Gaps between obstacles >= 0.6 m: wide enough for a robot and its margin.
            if all(math.dist(c, o) - bound - b >= 0.6 for o, b in centres):
                obstacles.append(candidate)
                centres.append((c, bound))
                break
    return build_scenario(
        name=f"mixed_s{seed}",
        description=f"{n} robots cross a ring of radius {radius:.2f} m among "
        f"{len(obstacles)} static obstacles",
        duration=crossing_duration(2 * radius + 1.0, least=40.0),
        filter=filter_table("moving"),
        obstacles=obstacles,
        robots=robots,
    )


def _walls(half_x: float, half_y: float) -> list[Obstacle]:
    """The four walls (segments) of the room ``[-half_x, half_x] x [-half_y, half_y]`` (m)."""
    corners = [(-half_x, -half_y), (half_x, -half_y), (half_x, half_y), (-half_x, half_y)]
    return [Segment(a=corners[k], b=corners[(k + 1) % 4]) for k in range(4)]


def _spread(
    rng: np.random.Generator,
    n: int,
    draw: Callable[[], tuple[float, float]],
    fits: Callable[[tuple[float, float]], bool],
    *,
    apart: float = 0.6,
    taken: Sequence[tuple[float, float]] = (),
) -> list[tuple[float, float]] | None:
    """``n`` points from ``draw()`` that ``fits`` and lie ``apart`` m from each other and
    from ``taken``; None when 200 draws per point do not find them."""
    del rng  # the draws come from ``draw``; kept for the generators' uniform signature
    out: list[tuple[float, float]] = []
    for _ in range(n):
        for _ in range(200):
            p = draw()
            if fits(p) and all(math.dist(p, q) >= apart for q in (*out, *taken)):
                out.append(p)
                break
        else:
            return None
    return out


def _room_crowd(rng: np.random.Generator, seed: int) -> Scenario:
    """A walled room with 2-4 pillars; 8-12 robots from random starts to random goals."""
    half_x, half_y = rng.uniform(1.8, 2.2), rng.uniform(1.5, 1.8)
    n = int(rng.integers(8, 13))
    obstacles = _walls(half_x, half_y)
    pillars: list[tuple[tuple[float, float], float]] = []
    for _ in range(int(rng.integers(2, 5))):
        for _ in range(50):
            c = (rng.uniform(-half_x + 0.9, half_x - 0.9), rng.uniform(-half_y + 0.9, half_y - 0.9))
            r = rng.uniform(0.1, 0.2)
            # gaps >= 0.7 m between pillars: room for a robot and its margin
            if all(math.dist(c, o) - r - b >= 0.7 for o, b in pillars):
                pillars.append((c, r))
                obstacles.append(Circle(center=c, radius=r))
                break

    def draw() -> tuple[float, float]:
        return (rng.uniform(-half_x + 0.4, half_x - 0.4), rng.uniform(-half_y + 0.4, half_y - 0.4))

    def free(p: tuple[float, float]) -> bool:
        return all(math.dist(p, c) - r >= 0.4 for c, r in pillars)

    starts = _spread(rng, n, draw, free) or []
    goals: list[tuple[float, float]] = []
    for a in starts:
        pick = _spread(rng, 1, draw, lambda g, a=a: free(g) and math.dist(a, g) >= 1.5, taken=goals)
        if pick is None:
            break
        goals += pick
    robots = [
        RobotSpec(name=f"tb{k}", start=(*a, rng.uniform(-math.pi, math.pi)), goal=g)
        for k, (a, g) in enumerate(zip(starts, goals, strict=False))
    ]
    if len(robots) < n:
        raise ScenarioError([f"placed only {len(robots)} of {n} robots"], source="room-crowd")
    trip = max(math.dist(a, g) for a, g in zip(starts, goals, strict=True))
    return build_scenario(
        name=f"room_crowd_s{seed}",
        description=f"{n} robots cross a {2 * half_x:.1f} x {2 * half_y:.1f} m walled room "
        f"with {len(pillars)} pillars, random starts and goals",
        duration=crossing_duration(trip + 2.0, least=60.0),
        filter=filter_table("moving"),
        obstacles=obstacles,
        robots=robots,
    )


def _door_queue(rng: np.random.Generator, seed: int) -> Scenario:
    """Two rooms joined by one door; 2-3 robots on each side all change rooms."""
    half_x, half_y = 2.6, 1.4
    wall, door = rng.uniform(0.1, 0.2), rng.uniform(0.8, 1.0)
    door_y = rng.uniform(-0.2, 0.2)
    t, top, bottom = wall / 2.0, door_y + door / 2.0, door_y - door / 2.0
    obstacles = _walls(half_x, half_y)
    obstacles.append(Polygon(vertices=((-t, top), (t, top), (t, half_y), (-t, half_y))))
    obstacles.append(Polygon(vertices=((-t, -half_y), (t, -half_y), (t, bottom), (-t, bottom))))
    per_side = int(rng.integers(2, 4))

    def side(sign: float) -> Callable[[], tuple[float, float]]:
        return lambda: (
            sign * rng.uniform(0.8, half_x - 0.4),
            rng.uniform(-half_y + 0.4, half_y - 0.4),
        )

    def anywhere(_p: tuple[float, float]) -> bool:
        return True

    left = _spread(rng, per_side, side(-1), anywhere) or []
    right = _spread(rng, per_side, side(1), anywhere) or []
    to_right = _spread(rng, per_side, side(1), anywhere) or []
    to_left = _spread(rng, per_side, side(-1), anywhere) or []
    if min(len(left), len(right), len(to_right), len(to_left)) < per_side:
        raise ScenarioError(["could not place the robots"], source="door-queue")
    robots = []
    pairs = [*zip(left, to_right, strict=True), *zip(right, to_left, strict=True)]
    for k, (a, g) in enumerate(pairs):
        heading = (0.0 if a[0] < 0 else math.pi) + rng.uniform(-0.5, 0.5)
        robots.append(RobotSpec(name=f"tb{k}", start=(*a, heading), goal=g))
    trip = max(math.dist(r.start[:2], r.goal) for r in robots)
    return build_scenario(
        name=f"door_queue_s{seed}",
        description=f"{2 * per_side} robots change rooms through one {door:.2f} m door "
        f"in a {wall:.2f} m wall, {per_side} from each side",
        duration=crossing_duration(trip + 2.0 * per_side, least=60.0),
        filter=filter_table("moving"),
        obstacles=obstacles,
        robots=robots,
    )


def _intersection(rng: np.random.Generator, seed: int) -> Scenario:
    """Two corridors crossing at right angles; a robot from the end of each arm drives
    to the end of the opposite arm (3 or 4 robots)."""
    width = rng.uniform(1.1, 1.4)
    arm = rng.uniform(2.0, 2.4)
    w = width / 2.0
    obstacles: list[Obstacle] = []
    for sx, sy in ((1, 1), (-1, 1), (-1, -1), (1, -1)):  # the corner walls of each quadrant
        obstacles.append(Segment(a=(sx * w, sy * w), b=(sx * arm, sy * w)))
        obstacles.append(Segment(a=(sx * w, sy * w), b=(sx * w, sy * arm)))
    for angle in (0.0, math.pi / 2, math.pi, 3 * math.pi / 2):  # the arms' end walls
        ends = _transform([(arm, -w), (arm, w)], angle, (0.0, 0.0))
        obstacles.append(Segment(a=ends[0], b=ends[1]))
    arms = [0.0, math.pi / 2, math.pi, 3 * math.pi / 2]
    if rng.uniform() < 0.5:
        arms.pop(int(rng.integers(0, 4)))
    robots = []
    for k, angle in enumerate(arms):
        lateral = rng.uniform(-0.15, 0.15)
        start = _transform([(arm - 0.5, lateral)], angle, (0.0, 0.0))[0]
        goal = _transform([(-(arm - 0.5), lateral)], angle, (0.0, 0.0))[0]
        heading = angle + math.pi + rng.uniform(-0.2, 0.2)
        robots.append(RobotSpec(name=f"tb{k}", start=(*start, heading), goal=goal))
    return build_scenario(
        name=f"intersection_s{seed}",
        description=f"two {width:.2f} m corridors cross; {len(robots)} robots drive through "
        "the crossing to the opposite arm",
        duration=crossing_duration(2 * arm, least=60.0),
        filter=filter_table("moving"),
        obstacles=obstacles,
        robots=robots,
    )


def _pillar_swap(rng: np.random.Generator, seed: int) -> Scenario:
    """4-8 robots on a circle swap to the antipodes around a central pillar; seed 0
    exactly symmetric, seeds >= 1 perturbed as the swaps are."""
    n = 4 + 2 * int(rng.integers(0, 3)) if seed else 6
    pillar = rng.uniform(0.25, 0.45) if seed else 0.35
    radius = max(swap_radius(n), pillar + 0.9)
    robots = _swap_robots(rng, seed, n, radius)
    what = "exactly symmetric" if not seed else f"perturbed (seed {seed})"
    return build_scenario(
        name=f"pillar_swap_s{seed}",
        description=f"{n} robots on a circle of radius {radius:.2f} m swap around a pillar "
        f"of radius {pillar:.2f} m, {what}",
        duration=crossing_duration(math.pi * radius + 1.0, least=40.0),
        filter=filter_table("moving"),
        obstacles=[Circle(center=(0.0, 0.0), radius=pillar)],
        robots=robots,
    )


#: The controller of the traffic family's non-reacting robots, and their speed (m/s).
TRAFFIC_CONTROLLER, TRAFFIC_SPEED = "agents.traffic:NonReacting", 0.1


def _traffic(rng: np.random.Generator, seed: int) -> Scenario:
    """One ce-cbf robot crosses 3-4 lanes of non-reacting traffic (robots that drive
    straight across at 0.1 m/s and never slow down or turn for anything)."""
    lanes = int(rng.integers(3, 5))
    xs = np.linspace(-1.2, 1.2, lanes) + rng.uniform(-0.1, 0.1, lanes)
    y0 = rng.uniform(-0.3, 0.3)
    ego = RobotSpec(
        name="tb0",
        start=(-2.2, y0, rng.uniform(-0.2, 0.2)),
        goal=(2.2, y0 + rng.uniform(-0.3, 0.3)),
        filter=filter_table("moving"),
    )
    robots = [ego]
    for k, x in enumerate(xs.tolist()):
        side = 1.0 if rng.uniform() < 0.5 else -1.0
        # it starts where it meets the ego at the lane when both drive at full speed
        # (the ego at 0.2 m/s from x = -2.2 m), give or take 0.25 m: a near miss or a
        # collision course, for the ego to avoid
        meet = (x + 2.2) / 0.2
        away = max(0.5, TRAFFIC_SPEED * meet + rng.uniform(-0.25, 0.25))
        robots.append(
            RobotSpec(
                name=f"car{k}",
                start=(x, y0 + side * away, -side * math.pi / 2),
                goal=(x, y0 - side * 2.6),
                filter={"variant": TRAFFIC_CONTROLLER, "speed": TRAFFIC_SPEED},
            )
        )
    trip = max(math.dist(r.start[:2], r.goal) / (TRAFFIC_SPEED if k else 0.2)
               for k, r in enumerate(robots))  # fmt: skip
    return build_scenario(
        name=f"traffic_s{seed}",
        description=f"one ce-cbf robot crosses {lanes} lanes of non-reacting robots "
        f"({TRAFFIC_SPEED} m/s, blind to everything)",
        duration=5.0 * math.ceil(max(40.0, 1.5 * trip) / 5.0),
        filter={},
        obstacles=(),
        robots=robots,
    )


# ---------------------------------------------------------------------------
# The registry
# ---------------------------------------------------------------------------


@dataclass(frozen=True)
class Family:
    """One scenario family: a name, what it tests, and its generator."""

    name: str
    description: str
    make: Callable[[np.random.Generator, int], Scenario]

    def generate(self, seed: int) -> Scenario:
        """The family's scenario for ``seed`` (>= 0): deterministic and validated.

        Raises:
            FamilyError: ``seed`` is negative, or no valid scenario in
                :data:`MAX_ATTEMPTS` draws (a bug in the generator).
        """
        if not isinstance(seed, int) or seed < 0:
            raise FamilyError(f"{self.name}: seed must be a whole number >= 0, got {seed!r}")
        key = zlib.crc32(self.name.encode())
        last = ""
        for attempt in range(MAX_ATTEMPTS):
            rng = np.random.default_rng([key, seed, attempt])
            try:
                scenario = self.make(rng, seed)
            except ScenarioError as exc:
                last = str(exc)
                continue
            problems = placement_problems(scenario)
            if not problems:
                return scenario
            last = "; ".join(problems)
        raise FamilyError(
            f"{self.name} seed {seed}: no valid scenario in {MAX_ATTEMPTS} draws; last: {last}"
        )


def _registry() -> dict[str, Family]:
    families = [
        Family(f"swap-{n}", f"{n}-robot circle swap", _swap(n)) for n in SWAP_SIZES
    ]  # fmt: skip
    families += [
        Family(
            "corridor-headon",
            "two robots head-on in a 1.1 m corridor between two rooms",
            _perturbed_builtin("corridor", "corridor-headon", shift_goals=True),
        ),
        Family("doorway", "two rooms joined by a door; one robot each way", _doorway),
        Family(
            "nonconvex-paper",
            "the paper's C-shaped trap, one robot",
            _perturbed_builtin("nonconvex", "nonconvex-paper", shift_goals=False),
        ),
        Family("trap-random", "one robot, a random U, C or L trap", _trap_random),
        Family("mixed", "4-6 robots crossing among random discs and boxes", _mixed),
        Family(
            "room-crowd",
            "8-12 robots, random starts and goals, in a walled room with pillars",
            _room_crowd,
        ),
        Family(
            "door-queue", "2-3 robots from each side change rooms through one door", _door_queue
        ),
        Family("intersection", "3-4 robots through a crossing of two corridors", _intersection),
        Family("pillar-swap", "4-8 robots swap around a central pillar", _pillar_swap),
        Family(
            "traffic",
            "one robot crosses lanes of non-reacting robots (agents/traffic.py)",
            _traffic,
        ),
    ]
    return {f.name: f for f in families}


#: Every family by name, in the suite's order.
FAMILIES: dict[str, Family] = _registry()


def family(name: str) -> Family:
    """The family called ``name``; :class:`FamilyError` listing the known ones otherwise."""
    try:
        return FAMILIES[name]
    except KeyError:
        raise FamilyError(
            f"unknown family {name!r}; known: {', '.join(FAMILIES)} (or 'swap' for every swap)"
        ) from None


def generate(name: str, seed: int) -> Scenario:
    """Scenario ``seed`` of family ``name`` (see :meth:`Family.generate`)."""
    return family(name).generate(seed)
