"""The scenario model: the validated, immutable description of a run.

Units: metres, seconds, radians. Build one with :func:`schemas.scenario.parse_scenario`
or :func:`schemas.scenario.load_scenario`.
"""

from __future__ import annotations

import dataclasses
import math
import re
from collections.abc import Mapping
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from schemas.actuator import ActuatorConfig
from schemas.actuator import resolve as resolve_actuator
from schemas.geometry import segment_distances
from schemas.validate import Bounds

#: How far (m) beyond its obstacles, starts and goals a scenario's goals may be set.
GOAL_MARGIN = 1.0
#: Robot and scenario names must match this.
NAME_PATTERN = re.compile(r"[a-z0-9_]+")
#: Names no robot may take (the world process publishes under it).
RESERVED_NAMES = frozenset({"world"})


class ScenarioError(ValueError):
    """A scenario is malformed or inconsistent.

    ``errors`` holds one message per problem, each starting with its key path;
    ``str(error)`` is ``source`` followed by all of them, one per line.
    """

    def __init__(self, errors: list[str], *, source: str = "<scenario>") -> None:
        self.errors = list(errors)
        self.source = source
        if len(self.errors) == 1:
            text = f"{source}: {self.errors[0]}"
        else:
            text = f"{source}: {len(self.errors)} problems:\n" + "\n".join(
                f"  {e}" for e in self.errors
            )
        super().__init__(text)


# ---------------------------------------------------------------------------
# Data model
# ---------------------------------------------------------------------------


#: Named LiDAR fault models for ``[lidar] model``: the rates they set.
#: ``robotarium``: the Robotarium's published LiDAR model (3 % relative range
#: error, 3.5 % dropped returns, 1.4 % outliers).
LIDAR_MODELS: dict[str, dict[str, float]] = {
    "robotarium": {"noise": 0.03, "dropout": 0.035, "outliers": 0.014},
}


@dataclass(frozen=True)
class LidarConfig:
    """The LiDAR every robot carries, and its faults (see :func:`world.lidar.apply_faults`).

    Attributes:
        rays: number of rays, evenly spread over a full turn.
        range: maximum range (m); a ray with no return reads exactly this.
        period: scan period (s), a whole multiple of the scenario's ``dt``.
        noise: relative range error: a return at true range r reads
            ``r (1 + e)``, ``e ~ Normal(0, noise)``, clipped to ``[0, range)``.
        dropout: probability in [0, 1] that a return reads no return (``range``).
        outliers: probability in [0, 1] that any ray reads a uniformly random
            range in ``[0, range)``.
        delay: scan delay (s), a whole multiple of ``dt``: each scan is
            published this much later, stamped with its capture time.
        seed: seed (int >= 0) of the fault model's random draws.
        model: name of the :data:`LIDAR_MODELS` entry the rates not given
            explicitly came from, or None.
    """

    rays: int = 360
    range: float = 0.5
    period: float = 0.02
    noise: float = 0.0
    dropout: float = 0.0
    outliers: float = 0.0
    delay: float = 0.0
    seed: int = 0
    model: str | None = None

    @property
    def faulty(self) -> bool:
        """Whether any fault rate is nonzero (scans differ from exact ones)."""
        return self.noise > 0 or self.dropout > 0 or self.outliers > 0


@dataclass(frozen=True)
class Polygon:
    """A closed outline; the last vertex joins the first. Solid for start/goal checks."""

    vertices: tuple[tuple[float, float], ...]

    def segments(self) -> np.ndarray:
        """Edges as rows ``[ax, ay, bx, by]`` (m), shape (K, 4), K = number of vertices."""
        v = np.asarray(self.vertices, dtype=float)
        return np.hstack([v, np.roll(v, -1, axis=0)])

    def circles(self) -> np.ndarray:
        """No circles: shape (0, 3)."""
        return np.empty((0, 3))

    def contains(self, xy: tuple[float, float]) -> bool:
        """Whether point ``xy`` (m) is strictly inside the outline (even-odd rule)."""
        x, y = xy
        inside = False
        for ax, ay, bx, by in self.segments():
            if (ay > y) != (by > y):
                cross_x = ax + (y - ay) * (bx - ax) / (by - ay)
                if x < cross_x:
                    inside = not inside
        return inside

    def distance(self, xy: tuple[float, float]) -> float:
        """Distance (m) from ``xy`` to the outline."""
        return float(segment_distances(np.asarray([xy], float), self.segments()).min())


@dataclass(frozen=True)
class Circle:
    """A solid disc."""

    center: tuple[float, float]
    radius: float

    def segments(self) -> np.ndarray:
        """No segments: shape (0, 4)."""
        return np.empty((0, 4))

    def circles(self) -> np.ndarray:
        """This disc as one row ``[cx, cy, radius]`` (m), shape (1, 3)."""
        return np.array([[self.center[0], self.center[1], self.radius]], dtype=float)

    def contains(self, xy: tuple[float, float]) -> bool:
        """Whether ``xy`` is strictly inside the disc."""
        return math.dist(xy, self.center) < self.radius

    def distance(self, xy: tuple[float, float]) -> float:
        """Distance (m) from ``xy`` to the rim."""
        return abs(math.dist(xy, self.center) - self.radius)


@dataclass(frozen=True)
class Segment:
    """A thin wall from ``a`` to ``b``."""

    a: tuple[float, float]
    b: tuple[float, float]

    def segments(self) -> np.ndarray:
        """This wall as one row ``[ax, ay, bx, by]`` (m), shape (1, 4)."""
        return np.array([[*self.a, *self.b]], dtype=float)

    def circles(self) -> np.ndarray:
        """No circles: shape (0, 3)."""
        return np.empty((0, 3))

    def contains(self, xy: tuple[float, float]) -> bool:
        """A segment has no inside."""
        return False

    def distance(self, xy: tuple[float, float]) -> float:
        """Distance (m) from ``xy`` to the wall."""
        return float(segment_distances(np.asarray([xy], float), self.segments())[0, 0])


Obstacle = Polygon | Circle | Segment


@dataclass(frozen=True)
class RobotSpec:
    """One robot: its name, start pose ``(x, y, heading)`` and goal ``(x, y)``.

    ``filter`` holds this robot's overrides of the scenario's ``[filter]`` table,
    ``actuator`` those of its ``[actuator]`` table (:mod:`schemas.actuator`).
    """

    name: str
    start: tuple[float, float, float]
    goal: tuple[float, float]
    filter: dict[str, Any] = field(default_factory=dict)
    actuator: dict[str, Any] = field(default_factory=dict)


@dataclass(frozen=True)
class Expect:
    """What a successful run achieves; ``None`` means not checked.

    Attributes:
        reach_all_within: every robot's look-ahead point within 0.05 m of its
            goal by this simulated time (s).
        max_contacts: most contacts (robot-obstacle plus robot-robot starts)
            allowed over the whole run.
    """

    reach_all_within: float | None = None
    max_contacts: int | None = None

    def violations(self, t_reach: dict[str, float | None], contacts: int) -> list[str]:
        """What a run with these reach times (s, None = never) and contacts broke."""
        broken = []
        if self.reach_all_within is not None:
            late = [n for n, t in t_reach.items() if t is None or t > self.reach_all_within + 1e-9]
            if late:
                broken.append(f"not at goal within {self.reach_all_within} s: {late}")
        if self.max_contacts is not None and contacts > self.max_contacts:
            broken.append(f"{contacts} contacts > max_contacts {self.max_contacts}")
        return broken


@dataclass(frozen=True)
class Scenario:
    """A validated scenario. Build with :func:`load_scenario` or :func:`parse_scenario`.

    ``source_text`` is TOML that parses back to this scenario: the file as read,
    or (after :meth:`with_overrides`) a regenerated equivalent.
    """

    name: str
    description: str
    duration: float
    dt: float
    lidar: LidarConfig
    filter: dict[str, Any]
    obstacles: tuple[Obstacle, ...]
    robots: tuple[RobotSpec, ...]
    expect: Expect
    source_text: str = field(default="", repr=False, compare=False)
    actuator: dict[str, Any] = field(default_factory=dict)

    @property
    def ticks(self) -> int:
        """Number of ``dt`` steps in ``duration``."""
        return int(round(self.duration / self.dt))

    @property
    def scan_every(self) -> int:
        """Ticks between two LiDAR scans (``lidar.period / dt``)."""
        return max(1, int(round(self.lidar.period / self.dt)))

    @property
    def scan_delay_ticks(self) -> int:
        """Ticks between capturing a scan and publishing it (``lidar.delay / dt``)."""
        return int(round(self.lidar.delay / self.dt))

    def robot_names(self) -> list[str]:
        """Robot names in file order."""
        return [r.name for r in self.robots]

    def robot(self, name: str) -> RobotSpec:
        """The robot called ``name``; ``KeyError`` naming the known ones otherwise."""
        for r in self.robots:
            if r.name == name:
                return r
        raise KeyError(f"no robot {name!r} in scenario {self.name!r}; robots: {self.robot_names()}")

    def robot_params(self, name: str) -> dict[str, Any]:
        """Filter parameters of robot ``name``: ``[filter]`` merged with its overrides."""
        return {**self.filter, **self.robot(name).filter}

    def robot_actuator(self, name: str) -> ActuatorConfig:
        """The actuator model of robot ``name`` (:func:`schemas.actuator.resolve`)."""
        return resolve_actuator(self.actuator, self.robot(name).actuator, dt=self.dt)

    def segments(self) -> np.ndarray:
        """All static wall segments ``[ax, ay, bx, by]`` (m), shape (S, 4)."""
        return _stack([o.segments() for o in self.obstacles], 4)

    def circles(self) -> np.ndarray:
        """All static discs ``[cx, cy, r]`` (m), shape (C, 3)."""
        return _stack([o.circles() for o in self.obstacles], 3)

    def bounds(self, margin: float = GOAL_MARGIN) -> Bounds:
        """The box (m) around every obstacle, start and goal, grown by ``margin`` m:
        where a goal may be set (a goal outside it is refused as absurd)."""
        c = self.circles()
        pts = [
            self.segments().reshape(-1, 2),
            c[:, :2] - c[:, 2:3],
            c[:, :2] + c[:, 2:3],
            np.array([r.start[:2] for r in self.robots] + [r.goal for r in self.robots]),
        ]
        return Bounds.around(np.vstack(pts), margin)

    def with_overrides(
        self,
        *,
        duration: float | None = None,
        variant: str | None = None,
        lidar: Mapping[str, Any] | None = None,
        robot_filters: Mapping[str, Mapping[str, Any]] | None = None,
        actuator: Mapping[str, Any] | None = None,
    ) -> Scenario:
        """A copy with a new ``duration`` (s), filter ``variant`` and/or ``[lidar]`` keys.

        The variant replaces the scenario's and every robot's own. ``robot_filters``
        maps robot names to their whole filter table (the ``[filter]`` table is then
        emptied and each robot given its own). ``lidar`` maps
        ``[lidar]`` keys to new values (e.g. ``{"model": "robotarium", "seed": 3}``);
        a ``model`` key (None removes it) also drops the fault rates not given
        with it, so they come from the new model. The result is re-validated and
        its ``source_text`` regenerated. ``actuator`` replaces the ``[actuator]`` table
        and drops the robots' own (e.g. ``{"model": "turtlebot3-burger"}``).

        Raises:
            ScenarioError: an override is invalid.
        """
        from schemas.scenario.parse import FAULT_RATES, parse_scenario
        from schemas.scenario.writer import lidar_table, to_toml

        changed = self
        table = lidar_table(self.lidar)
        if lidar is not None:
            if "model" in lidar:
                for key in FAULT_RATES:
                    if key not in lidar:
                        table.pop(key, None)
            table.update(lidar)
            table = {k: v for k, v in table.items() if v is not None}
        if duration is not None:
            changed = dataclasses.replace(changed, duration=duration)
        if robot_filters is not None:
            robots = tuple(
                dataclasses.replace(r, filter=dict(robot_filters.get(r.name, r.filter)))
                if r.name in robot_filters
                else dataclasses.replace(r, filter={**changed.filter, **r.filter})
                for r in changed.robots
            )
            changed = dataclasses.replace(changed, filter={}, robots=robots)
        if actuator is not None:
            changed = dataclasses.replace(
                changed,
                actuator=dict(actuator),
                robots=tuple(dataclasses.replace(r, actuator={}) for r in changed.robots),
            )
        if variant is not None:
            robots = tuple(
                dataclasses.replace(r, filter={k: v for k, v in r.filter.items() if k != "variant"})
                for r in changed.robots
            )
            changed = dataclasses.replace(
                changed, filter={**changed.filter, "variant": variant}, robots=robots
            )
        return parse_scenario(to_toml(changed, table), source=f"{self.name} (with overrides)")


def _stack(parts: list[np.ndarray], width: int) -> np.ndarray:
    return np.vstack(parts) if parts else np.empty((0, width))

