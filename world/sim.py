"""Physics and bookkeeping of a scenario: pymunk bodies, LiDAR scans, per-robot records.

Robots are dynamic discs of radius :data:`~schemas.robot.ROBOT_RADIUS` driven as
unicycles: each :meth:`Sim.step` passes the commands through each robot's actuator
model (latency, speed and acceleration limits; :mod:`world.actuator`, ideal by
default), sets every body's velocity to ``v [cos theta, sin theta]`` and its angular
velocity to ``omega``, then advances pymunk by ``dt``. Walls (polygon outlines,
segments) and discs are static shapes, so pymunk stops robots at them instead of letting them pass.

Bookkeeping per robot: contact starts (robot-obstacle and robot-robot counted
separately; a touch that goes on counts once), the true clearance (robot body
surface to the nearest obstacle or other body, m, negative when overlapping;
its minimum over the run), path length (m) and the time its look-ahead point
first came within :data:`GOAL_TOLERANCE` of its goal.

LiDAR faults (``[lidar]`` noise, dropout, outliers; see
:func:`world.lidar.apply_faults`) are drawn per scan from a generator seeded
with ``(seed, tick)``: a scan depends only on the seed, the tick and the poses,
not on how often or whether earlier scans were read. Same scenario, same seed
and same commands give identical poses and scans.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
import pymunk
import pymunk.batch

from schemas.robot import GOAL_TOLERANCE, LOOKAHEAD, ROBOT_RADIUS
from schemas.scenario import Scenario
from world.actuator import Actuators
from world.lidar import SegmentGrid, apply_faults, cast_pairs, min_per_row

_ROBOT, _OBSTACLE = 1, 2


def _seed(seed: int) -> int:
    """``seed`` checked to be a whole number >= 0 (what numpy's seeding accepts)."""
    if not isinstance(seed, int | np.integer) or isinstance(seed, bool) or seed < 0:
        raise ValueError(f"seed must be a whole number >= 0, got {seed!r}")
    return int(seed)


@dataclass(frozen=True)
class Limits:
    """Command limits; commands beyond them are clamped (and reported).

    The filter's inputs stay well inside: |v| <= 0.2828 m/s and
    |omega| = |u_perp| / l <= 4.7 rad/s with l = 0.06 m.
    """

    v_max: float = 1.0  #: m/s
    omega_max: float = 10.0  #: rad/s


@dataclass(frozen=True)
class Event:
    """Something that happened during a step.

    Attributes:
        kind: ``"contact_start"``, ``"contact_end"`` or ``"goal_reached"``.
        robot: index of the robot concerned.
        other: what it touched: ``"obstacles[k]"`` or the other robot's name;
            ``""`` for ``goal_reached``.
        position: contact point (m) for a start, robot centre otherwise.
        time: simulated time (s) at the end of the step.
    """

    kind: str
    robot: int
    other: str
    position: tuple[float, float]
    time: float


@dataclass(frozen=True)
class StepInfo:
    """What :meth:`Sim.step` did.

    Attributes:
        tick: tick count after the step.
        time: simulated time after the step (s).
        events: contact starts and ends (one per robot involved) and goals reached.
        bad_command: (R,) bool, rows that held NaN/inf and were replaced by 0.
        clamped: (R,) bool, rows clamped to the :class:`Limits`.
        applied: (R, 2) ``[v, omega]`` the robots drove (m/s, rad/s): the commands after
            the :class:`Limits` and the actuator models.
    """

    tick: int
    time: float
    events: tuple[Event, ...]
    bad_command: np.ndarray
    clamped: np.ndarray
    applied: np.ndarray | None = None


@dataclass
class RobotStats:
    """Running record of one robot.

    Attributes:
        obstacle_contacts: contact starts with obstacles.
        robot_contacts: contact starts with other robots.
        min_clearance: smallest clearance so far (m); capped at the LiDAR range
            minus the robot radius (nothing nearer than that).
        path_length: distance travelled by the centre (m); teleports excluded.
        reached_at: first time (s) the look-ahead point came within
            :data:`GOAL_TOLERANCE` of the goal, or None.
    """

    obstacle_contacts: int = 0
    robot_contacts: int = 0
    min_clearance: float = math.inf
    path_length: float = 0.0
    reached_at: float | None = None

    @property
    def contacts(self) -> int:
        """All contact starts."""
        return self.obstacle_contacts + self.robot_contacts


class _BodyBatch:
    """The robots' bodies read and written in one call each (:mod:`pymunk.batch`), not
    attribute by attribute: at 128 robots the per-body Python setters and getters cost
    about as much as the physics. The same doubles go in and come out as through the
    attributes (a test steps both ways and compares every pose bit for bit).

    pymunk's batch functions walk every body of the space in its own order, the space's
    static body (which holds the obstacles) included; ``rows`` are where the robots are in
    that order, and the static body's row keeps its zero velocity.
    """

    _SET = pymunk.batch.BodyFields.VELOCITY | pymunk.batch.BodyFields.ANGULAR_VELOCITY
    _GET = pymunk.batch.BodyFields.POSITION | pymunk.batch.BodyFields.ANGLE

    def __init__(self, space: pymunk.Space, bodies: list[pymunk.Body]) -> None:
        self._space = space
        buf = pymunk.batch.Buffer()
        pymunk.batch.get_space_bodies(space, pymunk.batch.BodyFields.BODY_ID, buf)
        ids = np.frombuffer(buf.int_buf(), dtype=np.int64).tolist()
        row_of = {k: j for j, k in enumerate(ids)}
        others = set(ids) - {b.id for b in bodies}
        static = space.static_body
        if others - {static.id} or len(ids) > len(bodies) + 1:
            raise RuntimeError("world.sim: the space holds bodies other than the robots'")
        if tuple(static.velocity) != (0.0, 0.0) or static.angular_velocity != 0.0:
            raise RuntimeError("world.sim: the static body moves")
        self.rows = np.array([row_of[b.id] for b in bodies], dtype=np.intp)  # robot -> row
        self._get = pymunk.batch.Buffer()
        self._set = pymunk.batch.Buffer()
        self._vel = np.zeros((len(ids), 3))  # per row: vx, vy (m/s), omega (rad/s)

    def set_velocities(self, vx: np.ndarray, vy: np.ndarray, omega: np.ndarray) -> None:
        """Every robot's velocity (m/s, shape (R,) each, robot order) and turn rate (rad/s)."""
        r = self.rows
        self._vel[r, 0], self._vel[r, 1], self._vel[r, 2] = vx, vy, omega
        self._set.set_float_buf(self._vel.tobytes())
        pymunk.batch.set_space_bodies(self._space, self._SET, self._set)

    def read_poses(self, pose: np.ndarray) -> None:
        """Fill ``pose`` (shape (R, 3), robot order) with each body's x, y (m) and angle (rad)."""
        self._get.clear()
        pymunk.batch.get_space_bodies(self._space, self._GET, self._get)
        raw = np.frombuffer(self._get.float_buf(), dtype=np.float64).reshape(-1, 3)[self.rows]
        # per body: angle, x, y (pymunk.batch.get_body_layout)
        pose[:, 0], pose[:, 1], pose[:, 2] = raw[:, 1], raw[:, 2], raw[:, 0]


class Sim:
    """The world of one scenario: physics, LiDAR and bookkeeping.

    Args:
        scenario: what to simulate.
        limits: command limits (clamped beyond).
        seed: seed (int >= 0) of the LiDAR faults, used by :meth:`reset` unless it
            is given another; None means the scenario's ``lidar.seed``.
    """

    def __init__(
        self,
        scenario: Scenario,
        *,
        limits: Limits | None = None,
        seed: int | None = None,
    ) -> None:
        self.scenario = scenario
        self.limits = limits or Limits()
        self._limits = np.array([self.limits.v_max, self.limits.omega_max])
        self.names: tuple[str, ...] = tuple(r.name for r in scenario.robots)
        self.n = len(self.names)
        self._static_circles = scenario.circles()
        self._grid = SegmentGrid(scenario.segments(), radius=scenario.lidar.range)
        self._skip = len(self._static_circles) + np.arange(self.n)
        self._default_seed = scenario.lidar.seed if seed is None else _seed(seed)
        self.actuators = Actuators([scenario.robot_actuator(n) for n in self.names], scenario.dt)
        self.reset()

    # ---- lifecycle ----------------------------------------------------------

    def reset(self, seed: int | None = None) -> None:
        """Put every robot back at its start, zero the clock and the records.

        ``seed`` (int >= 0) seeds the LiDAR faults (irrelevant when the scenario has
        none); None means the constructor's seed.
        """
        self.seed = self._default_seed if seed is None else _seed(seed)
        self.tick = 0
        self.time = 0.0
        self.actuators.reset()
        space = pymunk.Space()
        space.gravity = (0.0, 0.0)
        # Overlap pymunk tolerates (m; the default 0.1 assumes pixels), and full correction of
        # any overlap at the next (sub)step: with velocities set anew each step, a weaker bias
        # would let a robot pushing on a wall sink into it.
        space.collision_slop = 1e-5
        space.collision_bias = 0.0
        self._space = space
        self._shape_owner: dict[pymunk.Shape, tuple[str, int]] = {}
        self._bodies: list[pymunk.Body] = []
        for k, o in enumerate(self.scenario.obstacles):
            for ax, ay, bx, by in o.segments():
                self._add_static(pymunk.Segment(space.static_body, (ax, ay), (bx, by), 0.0), k)
            for cx, cy, r in o.circles():
                self._add_static(pymunk.Circle(space.static_body, r, (cx, cy)), k)
        for i, spec in enumerate(self.scenario.robots):
            body = pymunk.Body(mass=1.0, moment=math.inf)
            body.position = spec.start[:2]
            body.angle = spec.start[2]
            shape = pymunk.Circle(body, ROBOT_RADIUS)
            shape.friction = 0.0
            shape.elasticity = 0.0
            shape.collision_type = _ROBOT
            space.add(body, shape)
            self._shape_owner[shape] = ("robot", i)
            self._bodies.append(body)
        self._batch = _BodyBatch(space, self._bodies)
        space.on_collision(_ROBOT, _OBSTACLE, begin=self._on_begin, separate=self._on_separate)
        space.on_collision(_ROBOT, _ROBOT, begin=self._on_begin, separate=self._on_separate)
        self._touch: dict[tuple[int, str], set[pymunk.Shape]] = {}
        self._pending: list[Event] = []
        self._goals = np.array([r.goal for r in self.scenario.robots], dtype=float).reshape(-1, 2)
        self._pose = np.array([r.start for r in self.scenario.robots], dtype=float).reshape(-1, 3)
        self._obstacle_contacts = np.zeros(self.n, dtype=np.int64)
        self._robot_contacts = np.zeros(self.n, dtype=np.int64)
        self._min_clearance = np.full(self.n, math.inf)
        self._path_length = np.zeros(self.n)
        self._reached_at = np.full(self.n, math.nan)
        # Discs the LiDAR and the clearance see: static ones, then one per robot body.
        self._discs = np.vstack([self._static_circles, np.zeros((self.n, 3))])
        self._discs[len(self._static_circles) :, 2] = ROBOT_RADIUS
        self._scans: np.ndarray | None = None
        self._observe(np.zeros(self.n))

    def _add_static(self, shape: pymunk.Shape, obstacle: int) -> None:
        shape.friction = 0.0
        shape.elasticity = 0.0
        shape.collision_type = _OBSTACLE
        self._space.add(shape)
        self._shape_owner[shape] = ("obstacle", obstacle)

    # ---- stepping -----------------------------------------------------------

    def step(self, commands: np.ndarray) -> StepInfo:
        """Apply unicycle commands for one ``dt`` and advance physics and records.

        Args:
            commands: (R, 2) rows ``[v (m/s), omega (rad/s)]`` in robot order.

        Raises:
            ValueError: ``commands`` does not have shape (R, 2).
        """
        cmd = np.array(commands, dtype=float)
        if cmd.shape != (self.n, 2):
            raise ValueError(f"commands must have shape ({self.n}, 2) [v, omega], got {cmd.shape}")
        bad = ~np.isfinite(cmd).all(axis=1)
        if bad.any():
            cmd[bad] = 0.0
        lim = self._limits
        clamped = (np.abs(cmd) > lim).any(axis=1)
        if clamped.any():
            np.clip(cmd, -lim, lim, out=cmd)
        cmd = self.actuators.apply(cmd)
        th = self._pose[:, 2]
        v = cmd[:, 0]
        self._batch.set_velocities(v * np.cos(th), v * np.sin(th), cmd[:, 1])
        self._pending = []
        # Two substeps: the first moves by the command and lets the solver remove the part
        # of it that pushes into a contact; the second moves with what is left and pushes out
        # any overlap the first made. Free motion is exactly v dt along the initial heading.
        half = self.scenario.dt / 2
        self._space.step(half)
        self._space.step(half)
        self.tick += 1
        self.time = round(self.tick * self.scenario.dt, 12)  # 13.04, not 13.040000000000001
        events = self._pending
        for k, e in enumerate(events):  # stamp with the time after the step
            events[k] = Event(e.kind, e.robot, e.other, e.position, self.time)
        old = self._pose[:, :2].copy()
        self._read_poses()
        step = self._pose[:, :2] - old
        events += self._observe(np.sqrt(step[:, 0] * step[:, 0] + step[:, 1] * step[:, 1]))
        self._pending = []
        return StepInfo(
            tick=self.tick,
            time=self.time,
            events=tuple(events),
            bad_command=bad,
            clamped=clamped,
            applied=cmd,
        )

    def _read_poses(self) -> None:
        self._batch.read_poses(self._pose)
        self._scans = None

    def _observe(self, moved: np.ndarray) -> list[Event]:
        """After the poses changed: clearance, LiDAR candidates, path length, goals reached."""
        horizon = self.scenario.lidar.range
        p = self._pose[:, :2]
        best = np.full(self.n, horizon)
        pi, si, dist = self._grid.near(p, horizon)
        if pi.size:
            min_per_row(best, pi, dist)
        discs = self._discs
        discs[len(self._static_circles) :, :2] = p
        dx = p[:, 0:1] - discs[None, :, 0]
        dy = p[:, 1:2] - discs[None, :, 1]
        rim = np.sqrt(dx * dx + dy * dy) - discs[None, :, 2]  # (R, C + R), m
        rim[np.arange(self.n), self._skip] = np.inf  # not its own body
        np.minimum(best, rim.min(axis=1), out=best)
        self._clearance = best - ROBOT_RADIUS
        cp, ci = np.nonzero(np.abs(rim) <= horizon)  # discs whose rim the LiDAR may reach
        self._candidates = (pi, si, cp, ci)
        self._scans = None
        np.minimum(self._min_clearance, self._clearance, out=self._min_clearance)
        self._path_length += moved
        la = self.lookahead_points() - self._goals
        near = (la[:, 0] * la[:, 0] + la[:, 1] * la[:, 1] <= GOAL_TOLERANCE**2) & np.isnan(
            self._reached_at
        )
        events: list[Event] = []
        for i in np.flatnonzero(near).tolist():
            self._reached_at[i] = self.time
            pos = (float(self._pose[i, 0]), float(self._pose[i, 1]))
            events.append(Event("goal_reached", i, "", pos, self.time))
        return events

    # ---- pymunk callbacks -----------------------------------------------------

    def _keys(self, arbiter: pymunk.Arbiter) -> list[tuple[int, str, pymunk.Shape]]:
        """(robot index, what it touches, the touching shape) for each robot in the pair."""
        a, b = arbiter.shapes
        oa, ob = self._shape_owner.get(a), self._shape_owner.get(b)
        if oa is None or ob is None:
            return []
        keys = []
        for (kind, idx), (okind, oidx), shape in ((oa, ob, b), (ob, oa, a)):
            if kind != "robot":
                continue
            other = f"obstacles[{oidx}]" if okind == "obstacle" else self.names[oidx]
            keys.append((idx, other, shape))
        return keys

    def _on_begin(self, arbiter: pymunk.Arbiter, space: pymunk.Space, _data: object) -> None:
        if space is not self._space:
            return
        points = arbiter.contact_point_set.points
        for i, other, shape in self._keys(arbiter):
            touching = self._touch.setdefault((i, other), set())
            if not touching:
                if other.startswith("obstacles["):
                    self._obstacle_contacts[i] += 1
                else:
                    self._robot_contacts[i] += 1
                if points:
                    a, b = points[0].point_a, points[0].point_b
                    pos = (float(a.x + b.x) / 2, float(a.y + b.y) / 2)
                else:
                    pos = (float(self._pose[i, 0]), float(self._pose[i, 1]))
                self._pending.append(Event("contact_start", i, other, pos, self.time))
            touching.add(shape)

    def _on_separate(self, arbiter: pymunk.Arbiter, space: pymunk.Space, _data: object) -> None:
        if space is not self._space:
            return
        for i, other, shape in self._keys(arbiter):
            touching = self._touch.get((i, other))
            if not touching:
                continue
            touching.discard(shape)
            if not touching:
                body = self._bodies[i]
                pos = (float(body.position.x), float(body.position.y))
                self._pending.append(Event("contact_end", i, other, pos, self.time))

    # ---- read-outs ------------------------------------------------------------

    def poses(self) -> np.ndarray:
        """(R, 3) poses ``[x (m), y (m), heading (rad, in [-pi, pi))]``, a copy."""
        pose = self._pose.copy()
        pose[:, 2] = (pose[:, 2] + math.pi) % (2 * math.pi) - math.pi
        return pose

    def lookahead_points(self, l: float = LOOKAHEAD) -> np.ndarray:  # noqa: E741
        """(R, 2) points ``l`` metres ahead of each robot centre (m)."""
        p = self._pose
        return p[:, :2] + l * np.stack([np.cos(p[:, 2]), np.sin(p[:, 2])], axis=1)

    def goals(self) -> np.ndarray:
        """(R, 2) current goals (m), a copy."""
        return self._goals.copy()

    def clearances(self) -> np.ndarray:
        """(R,) current clearance of each robot (m), capped at LiDAR range minus radius."""
        return self._clearance.copy()

    def stats(self) -> list[RobotStats]:
        """Per-robot records so far (copies), in robot order."""
        return [
            RobotStats(
                obstacle_contacts=int(self._obstacle_contacts[i]),
                robot_contacts=int(self._robot_contacts[i]),
                min_clearance=float(self._min_clearance[i]),
                path_length=float(self._path_length[i]),
                reached_at=None if math.isnan(self._reached_at[i]) else float(self._reached_at[i]),
            )
            for i in range(self.n)
        ]

    def reached_times(self) -> np.ndarray:
        """(R,) time (s) each look-ahead point first came near its goal; NaN if not yet."""
        return self._reached_at.copy()

    def all_reached(self) -> bool:
        """Whether every robot has reached its goal (cheap; for per-tick checks)."""
        return not np.isnan(self._reached_at).any()

    def scans(self) -> np.ndarray:
        """(R, rays) float32 LiDAR ranges (m) at the current poses.

        Ray j of robot i is at ``heading_i + j * 2 pi / rays`` from its centre;
        no return reads exactly the LiDAR range. With ``[lidar]`` faults, they are
        applied with draws seeded by ``(seed, tick)``. Computed once per pose.
        """
        if self._scans is None:
            lidar = self.scenario.lidar
            pi, si, cp, ci = self._candidates  # picked by _observe at these poses
            ranges = cast_pairs(
                self._pose[:, :2],
                self._pose[:, 2],
                rays=lidar.rays,
                max_range=lidar.range,
                segment_origin=pi,
                segments=self._grid.segments[si],
                circle_origin=cp,
                circles=self._discs[ci],
            )
            if lidar.faulty:
                ranges = apply_faults(
                    ranges,
                    max_range=lidar.range,
                    noise=lidar.noise,
                    dropout=lidar.dropout,
                    outliers=lidar.outliers,
                    rng=np.random.Generator(np.random.PCG64((self.seed, self.tick))),
                )
            self._scans = ranges
        return self._scans

    def scan(self, i: int) -> np.ndarray:
        """(rays,) float32 ranges of robot ``i`` (see :meth:`scans`)."""
        return self.scans()[i]

    # ---- changes from outside -----------------------------------------------------

    def set_goal(self, i: int, xy: tuple[float, float] | np.ndarray) -> None:
        """Give robot ``i`` a new goal (m); its reach time starts over."""
        goal = np.asarray(xy, dtype=float).reshape(2)
        if not np.isfinite(goal).all():
            raise ValueError(f"goal of robot {i} must be 2 finite numbers (m), got {xy!r}")
        self._goals[i] = goal
        self._reached_at[i] = math.nan

    def set_pose(self, i: int, pose: tuple[float, float, float] | np.ndarray) -> None:
        """Teleport robot ``i`` to ``(x, y, heading)`` (m, m, rad); not added to its path."""
        p = np.asarray(pose, dtype=float).reshape(3)
        if not np.isfinite(p).all():
            raise ValueError(f"pose of robot {i} must be 3 finite numbers, got {pose!r}")
        body = self._bodies[i]
        body.position = (float(p[0]), float(p[1]))
        body.angle = float(p[2])
        body.velocity = (0.0, 0.0)
        self.actuators.stop(i)
        self._space.reindex_shapes_for_body(body)
        self._pose[i] = p
        self._scans = None
        self._observe(np.zeros(self.n))

    def summary(self) -> dict[str, object]:
        """JSON-ready per-robot records and totals (robot-robot contacts counted per pair)."""
        stats = self.stats()
        robots = {
            name: {
                "obstacle_contacts": s.obstacle_contacts,
                "robot_contacts": s.robot_contacts,
                "min_clearance": s.min_clearance,
                "path_length": s.path_length,
                "reached_at": s.reached_at,
            }
            for name, s in zip(self.names, stats, strict=True)
        }
        obstacle = sum(s.obstacle_contacts for s in stats)
        pairs = sum(s.robot_contacts for s in stats) // 2
        reached = [s.reached_at for s in stats]
        return {
            "time": self.time,
            "robots": robots,
            "contacts": obstacle + pairs,
            "obstacle_contacts": obstacle,
            "robot_contacts": pairs,
            "all_reached_at": None if None in reached else max(reached),  # type: ignore[type-var]
            "min_clearance": min((s.min_clearance for s in stats), default=math.inf),
        }
