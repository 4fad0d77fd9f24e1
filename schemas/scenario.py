"""Scenario files: TOML in, a validated immutable :class:`Scenario` out.

A scenario is the whole description of a run: the map (obstacles), the robots
(start pose, goal, filter parameters), timing (``duration``, ``dt``), the LiDAR
and what the run is expected to achieve. Units: metres, seconds, radians.

Every problem found while parsing is collected and raised together as one
:class:`ScenarioError`, each line naming the key path it concerns, e.g.
``robots[2].start: expected [x, y, heading] of 3 numbers, got 2``.

Built-in scenarios are package data in ``schemas/scenarios/<name>.toml``.
"""

from __future__ import annotations

import dataclasses
import importlib.resources
import math
import re
import tomllib
from collections.abc import Mapping
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from schemas.actuator import ActuatorConfig, ActuatorError
from schemas.actuator import resolve as resolve_actuator
from schemas.geometry import segment_distances
from schemas.robot import ROBOT_RADIUS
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
        changed = self
        table = lidar_table(self.lidar)
        if lidar is not None:
            if "model" in lidar:
                for key in _FAULT_RATES:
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
        return parse_scenario(_to_toml(changed, table), source=f"{self.name} (with overrides)")


def _stack(parts: list[np.ndarray], width: int) -> np.ndarray:
    return np.vstack(parts) if parts else np.empty((0, width))


# ---------------------------------------------------------------------------
# Loading
# ---------------------------------------------------------------------------


def builtin_names() -> list[str]:
    """Names of the built-in scenarios, sorted."""
    folder = importlib.resources.files("schemas") / "scenarios"
    return sorted(p.name[: -len(".toml")] for p in folder.iterdir() if p.name.endswith(".toml"))


def load_scenario(name_or_path: str) -> Scenario:
    """Load a built-in scenario by name, or a scenario file by path.

    Raises:
        ScenarioError: not a built-in name nor a readable file, or invalid.
    """
    if name_or_path in builtin_names():
        res = importlib.resources.files("schemas") / "scenarios" / f"{name_or_path}.toml"
        return parse_scenario(res.read_text(encoding="utf-8"), source=f"built-in {name_or_path}")
    path = Path(name_or_path)
    if not path.is_file():
        raise ScenarioError(
            [
                f"no such scenario: not a built-in ({', '.join(builtin_names())}) "
                "and not a file; give a built-in name or a path to a .toml file"
            ],
            source=name_or_path,
        )
    try:
        text = path.read_text(encoding="utf-8")
    except (OSError, UnicodeDecodeError) as exc:
        raise ScenarioError([f"cannot read: {exc}"], source=name_or_path) from exc
    return parse_scenario(text, source=str(path))


def parse_scenario(text: str, *, source: str) -> Scenario:
    """Parse and validate scenario TOML; ``source`` names it in error messages.

    Raises:
        ScenarioError: listing every problem found, each with its key path.
    """
    try:
        data = tomllib.loads(text)
    except tomllib.TOMLDecodeError as exc:
        raise ScenarioError([f"invalid TOML: {exc}"], source=source) from exc
    parser = _Parser()
    scenario = parser.scenario(data, text)
    if parser.errors:
        raise ScenarioError(parser.errors, source=source)
    assert scenario is not None
    return scenario


# ---------------------------------------------------------------------------
# Validation
# ---------------------------------------------------------------------------

_TOP_KEYS = (
    "name",
    "description",
    "duration",
    "dt",
    "lidar",
    "filter",
    "obstacles",
    "robots",
    "expect",
    "actuator",
)
_LIDAR_KEYS = ("rays", "range", "period", "noise", "dropout", "outliers", "delay", "seed", "model")
_FAULT_RATES = ("noise", "dropout", "outliers")
_ROBOT_KEYS = ("name", "start", "goal", "filter", "actuator")
_EXPECT_KEYS = ("reach_all_within", "max_contacts")
_OBSTACLE_KINDS = ("polygon", "circle", "segment")
_SOLID = "; polygons and circles are solid: enclose robots with segments (walls) instead"


class _Invalid(Exception):
    """One value is wrong; carries the message for the collector."""


def _is_number(value: Any) -> bool:
    return isinstance(value, int | float) and not isinstance(value, bool)


def _describe(value: Any) -> str:
    kinds = {bool: "a boolean", str: "a string", dict: "a table", list: "an array"}
    for kind, text in kinds.items():
        if isinstance(value, kind):
            return f"{text} ({value!r})" if kind is not dict else text
    return repr(value)


class _Parser:
    """Walks the TOML document, collecting every error with its key path."""

    def __init__(self) -> None:
        self.errors: list[str] = []

    def error(self, path: str, message: str) -> None:
        self.errors.append(f"{path}: {message}" if path else message)

    # ---- primitive checks (raise _Invalid) ---------------------------------

    @staticmethod
    def number(value: Any, *, positive: bool = False, nonnegative: bool = False) -> float:
        if not _is_number(value):
            raise _Invalid(f"expected a number, got {_describe(value)}")
        x = float(value)
        if not math.isfinite(x):
            raise _Invalid(f"expected a finite number, got {value!r}")
        if positive and x <= 0:
            raise _Invalid(f"must be > 0, got {value!r}")
        if nonnegative and x < 0:
            raise _Invalid(f"must be >= 0, got {value!r}")
        return x

    @staticmethod
    def vector(value: Any, n: int, what: str) -> tuple[float, ...]:
        if not isinstance(value, list) or len(value) != n:
            got = f"{len(value)}" if isinstance(value, list) else _describe(value)
            raise _Invalid(f"expected {what} of {n} numbers, got {got}")
        for x in value:
            if not _is_number(x) or not math.isfinite(float(x)):
                raise _Invalid(f"expected {what} of {n} finite numbers, got {value!r}")
        return tuple(float(x) for x in value)

    def checked(self, path: str, fn: Any, *args: Any, **kwargs: Any) -> Any:
        """Run ``fn``; on :class:`_Invalid` record it under ``path`` and return None."""
        try:
            return fn(*args, **kwargs)
        except _Invalid as exc:
            self.error(path, str(exc))
            return None

    def table(self, path: str, value: Any, keys: tuple[str, ...]) -> dict[str, Any] | None:
        if not isinstance(value, dict):
            self.error(path, f"expected a table, got {_describe(value)}")
            return None
        for key in value:
            if key not in keys:
                where = f"{path}.{key}" if path else key
                self.error(where, f"unknown key; expected one of: {', '.join(keys)}")
        return value

    def name(self, path: str, value: Any) -> str | None:
        if not isinstance(value, str):
            self.error(path, f"expected a string, got {_describe(value)}")
            return None
        if not NAME_PATTERN.fullmatch(value):
            self.error(path, f"invalid name {value!r}: use only a-z, 0-9 and _")
            return None
        return value

    # ---- sections -----------------------------------------------------------

    def scenario(self, data: dict[str, Any], text: str) -> Scenario | None:
        self.table("", data, _TOP_KEYS)
        for key in ("name", "duration", "robots"):
            if key not in data:
                self.error(key, "missing (required)")
        name = self.name("name", data["name"]) if "name" in data else None
        description = data.get("description", "")
        if not isinstance(description, str):
            self.error("description", f"expected a string, got {_describe(description)}")
        duration = (
            self.checked("duration", self.number, data["duration"], positive=True)
            if "duration" in data
            else None
        )
        dt = self.checked("dt", self.number, data.get("dt", 0.02), positive=True)
        if duration is not None and dt is not None and dt > duration:
            self.error("dt", f"{dt} s is longer than duration {duration} s")
        lidar = self.lidar(data.get("lidar", {}), dt)
        base = self.filter("filter", data.get("filter", {}), None)
        obstacles = self.obstacles(data.get("obstacles", []))
        robots = self.robots(data.get("robots", []), data.get("filter", {}))
        expect = self.expect(data.get("expect", {}))
        actuator = data.get("actuator", {})
        if not isinstance(actuator, dict):
            self.error("actuator", f"expected a table, got {_describe(actuator)}")
        elif dt is not None:
            self.actuators(actuator, robots, dt)
        if obstacles is not None and robots:
            self.placement(obstacles, robots)
        if self.errors:
            return None
        assert name is not None and duration is not None and dt is not None
        assert lidar is not None and base is not None and obstacles is not None
        assert expect is not None
        return Scenario(
            name=name,
            description=description,
            duration=duration,
            dt=dt,
            lidar=lidar,
            filter=base,
            obstacles=tuple(obstacles),
            robots=tuple(robots),
            expect=expect,
            source_text=text,
            actuator=dict(actuator),
        )

    def actuators(self, table: dict[str, Any], robots: list[RobotSpec], dt: float) -> None:
        """Check every robot's actuator model (the scenario's table, then the robot's)."""
        try:
            resolve_actuator(table, {}, dt=dt)
        except ActuatorError as exc:
            for key, message in exc.errors:
                self.error(f"actuator.{key}", message)
            return
        for i, r in enumerate(robots):
            if r is None or not r.actuator:
                continue
            try:
                resolve_actuator(table, r.actuator, dt=dt)
            except ActuatorError as exc:
                for key, message in exc.errors:
                    self.error(f"robots[{i}].actuator.{key}", message)

    def lidar(self, value: Any, dt: float | None) -> LidarConfig | None:
        table = self.table("lidar", value, _LIDAR_KEYS)
        if table is None:
            return None
        default = LidarConfig()
        rays = table.get("rays", default.rays)
        if not isinstance(rays, int) or isinstance(rays, bool) or rays < 1:
            self.error("lidar.rays", f"expected a whole number >= 1, got {_describe(rays)}")
            rays = None
        rng = self.checked(
            "lidar.range", self.number, table.get("range", default.range), positive=True
        )
        period = self.checked(
            "lidar.period", self.number, table.get("period", default.period), positive=True
        )
        if (
            period is not None
            and dt is not None
            and not self.multiple_of_dt("lidar.period", period, dt, least=1)
        ):
            period = None
        delay = self.checked(
            "lidar.delay", self.number, table.get("delay", default.delay), nonnegative=True
        )
        if (
            delay is not None
            and dt is not None
            and not self.multiple_of_dt("lidar.delay", delay, dt, least=0)
        ):
            delay = None
        seed = table.get("seed", default.seed)
        if not isinstance(seed, int) or isinstance(seed, bool) or seed < 0:
            self.error("lidar.seed", f"expected a whole number >= 0, got {_describe(seed)}")
            seed = None
        model = table.get("model")
        rates: dict[str, float] = {}
        if model is not None:
            if not isinstance(model, str) or model not in LIDAR_MODELS:
                self.error(
                    "lidar.model",
                    f"unknown model {_describe(model)}; expected one of: "
                    f"{', '.join(sorted(LIDAR_MODELS))} (or set noise, dropout, outliers)",
                )
                model = None
            else:
                rates.update(LIDAR_MODELS[model])
        ok = True
        for key in _FAULT_RATES:
            if key not in table:
                continue
            value = self.checked(f"lidar.{key}", self.number, table[key], nonnegative=True)
            if value is not None and key != "noise" and value > 1:
                self.error(f"lidar.{key}", f"is a probability: must be in [0, 1], got {value!r}")
                value = None
            if value is None:
                ok = False
            else:
                rates[key] = value
        if rays is None or rng is None or period is None or delay is None or seed is None:
            return None
        if not ok or ("model" in table and model is None):
            return None
        return LidarConfig(
            rays=rays, range=rng, period=period, delay=delay, seed=seed, model=model, **rates
        )

    def multiple_of_dt(self, path: str, value: float, dt: float, *, least: int) -> bool:
        """Whether ``value`` (s) is ``k dt`` for a whole ``k >= least``; records an error if not."""
        ratio = value / dt
        k = round(ratio)
        if k >= least and abs(ratio - k) <= 1e-9 * max(1.0, ratio):
            return True
        self.error(
            path,
            f"{value} s is not a whole multiple of dt = {dt} s; use e.g. {max(least, k) * dt:g}",
        )
        return False

    def filter(
        self, path: str, value: Any, base_table: Mapping[str, Any] | None
    ) -> dict[str, Any] | None:
        """Check a filter table's shape and return it.

        ``variant`` names the controller (a string); the other keys are its parameters,
        which only the controller can judge: ``zencbf run``, ``zencbf suite`` and the
        agent check them (:func:`agents.registry.check_tables`) before anything starts.
        """
        del base_table  # the merge is checked where the controller is known
        if not isinstance(value, dict):
            self.error(path, f"expected a table, got {_describe(value)}")
            return None
        variant = value.get("variant")
        if variant is not None and not (isinstance(variant, str) and variant.strip()):
            self.error(
                f"{path}.variant",
                "expected a controller name (e.g. \"ce-cbf\" or \"my_module:MyController\"), "
                f"got {_describe(variant)}",
            )
            return None
        return dict(value)

    def obstacles(self, value: Any) -> list[Obstacle] | None:
        if not isinstance(value, list):
            self.error("obstacles", f"expected an array of tables, got {_describe(value)}")
            return None
        result: list[Obstacle] = []
        ok = True
        for k, item in enumerate(value):
            obstacle = self.obstacle(f"obstacles[{k}]", item)
            ok &= obstacle is not None
            if obstacle is not None:
                result.append(obstacle)
        return result if ok else None

    def obstacle(self, path: str, value: Any) -> Obstacle | None:
        table = self.table(path, value, _OBSTACLE_KINDS)
        if table is None:
            return None
        kinds = [k for k in _OBSTACLE_KINDS if k in table]
        if len(kinds) != 1:
            self.error(
                path,
                f"needs exactly one of {', '.join(_OBSTACLE_KINDS)}; "
                f"got {', '.join(kinds) if kinds else 'none'}",
            )
            return None
        kind = kinds[0]
        where = f"{path}.{kind}"
        return self.checked(where, getattr(self, f"_{kind}"), table[kind])

    def _polygon(self, value: Any) -> Polygon:
        if not isinstance(value, list) or len(value) < 3:
            got = f"{len(value)}" if isinstance(value, list) else _describe(value)
            raise _Invalid(f"expected an array of at least 3 [x, y] vertices, got {got}")
        vertices = []
        for j, v in enumerate(value):
            try:
                vertices.append(self.vector(v, 2, "[x, y]"))
            except _Invalid as exc:
                raise _Invalid(f"vertex [{j}]: {exc}") from None
        for j in range(len(vertices)):
            if vertices[j] == vertices[(j + 1) % len(vertices)]:
                nxt = (j + 1) % len(vertices)
                raise _Invalid(
                    f"vertices [{j}] and [{nxt}] coincide; remove one (the outline "
                    "closes itself, do not repeat the first vertex)"
                )
        v = np.asarray(vertices)
        area = 0.5 * float(np.sum(v[:, 0] * np.roll(v[:, 1], -1) - np.roll(v[:, 0], -1) * v[:, 1]))
        if abs(area) < 1e-12:
            raise _Invalid("has zero area (all vertices on one line); use segments instead")
        return Polygon(vertices=tuple(vertices))  # type: ignore[arg-type]

    def _circle(self, value: Any) -> Circle:
        if not isinstance(value, dict):
            raise _Invalid(f"expected {{ center = [x, y], radius = r }}, got {_describe(value)}")
        unknown = set(value) - {"center", "radius"}
        if unknown or "center" not in value or "radius" not in value:
            raise _Invalid(f"expected exactly the keys center and radius, got {sorted(value)}")
        try:
            center = self.vector(value["center"], 2, "center [x, y]")
            radius = self.number(value["radius"], positive=True)
        except _Invalid as exc:
            raise _Invalid(f"{exc}") from None
        return Circle(center=center, radius=radius)  # type: ignore[arg-type]

    def _segment(self, value: Any) -> Segment:
        if not isinstance(value, list) or len(value) != 2:
            got = f"{len(value)}" if isinstance(value, list) else _describe(value)
            raise _Invalid(f"expected [[x, y], [x, y]] (2 end points), got {got}")
        a = self.vector(value[0], 2, "end point [x, y]")
        b = self.vector(value[1], 2, "end point [x, y]")
        if a == b:
            raise _Invalid("both end points are the same; a segment needs length")
        return Segment(a=a, b=b)  # type: ignore[arg-type]

    def robots(self, value: Any, base_table: Any) -> list[RobotSpec]:
        if not isinstance(value, list) or not value:
            self.error("robots", f"expected an array of one or more tables, got {_describe(value)}")
            return []
        result: list[RobotSpec] = []
        seen: dict[str, int] = {}
        base = base_table if isinstance(base_table, dict) else {}
        for i, item in enumerate(value):
            path = f"robots[{i}]"
            table = self.table(path, item, _ROBOT_KEYS)
            if table is None:
                continue
            for key in ("name", "start", "goal"):
                if key not in table:
                    self.error(f"{path}.{key}", "missing (required)")
            name = self.name(f"{path}.name", table["name"]) if "name" in table else None
            if name in RESERVED_NAMES:
                self.error(f"{path}.name", f"{name!r} is reserved; choose another name")
                name = None
            elif name is not None and name in seen:
                self.error(f"{path}.name", f"duplicate name {name!r} (also robots[{seen[name]}])")
                name = None
            if name is not None:
                seen[name] = i
            start = goal = None
            if "start" in table:
                start = self.checked(
                    f"{path}.start", self.vector, table["start"], 3, "[x, y, heading]"
                )
            if "goal" in table:
                goal = self.checked(f"{path}.goal", self.vector, table["goal"], 2, "[x, y]")
            overrides = self.filter(f"{path}.filter", table.get("filter", {}), base)
            actuator = table.get("actuator", {})
            if not isinstance(actuator, dict):
                self.error(f"{path}.actuator", f"expected a table, got {_describe(actuator)}")
                actuator = None
            if (
                name is not None
                and start is not None
                and goal is not None
                and overrides is not None
                and actuator is not None
            ):
                result.append(
                    RobotSpec(
                        name=name, start=start, goal=goal, filter=overrides, actuator=actuator
                    )
                )
            else:
                result.append(None)  # type: ignore[arg-type]  # placeholder keeps indices
        return result

    def expect(self, value: Any) -> Expect | None:
        table = self.table("expect", value, _EXPECT_KEYS)
        if table is None:
            return None
        reach = None
        if "reach_all_within" in table:
            reach = self.checked(
                "expect.reach_all_within", self.number, table["reach_all_within"], positive=True
            )
        contacts = table.get("max_contacts")
        if contacts is not None and (
            not isinstance(contacts, int) or isinstance(contacts, bool) or contacts < 0
        ):
            self.error(
                "expect.max_contacts", f"expected a whole number >= 0, got {_describe(contacts)}"
            )
            contacts = None
        return Expect(reach_all_within=reach, max_contacts=contacts)

    def placement(self, obstacles: list[Obstacle], robots: list[RobotSpec | None]) -> None:
        """Starts must not overlap each other or touch an obstacle; goals not inside one."""
        for i, r in enumerate(robots):
            if r is None:
                continue
            xy = r.start[:2]
            for j in range(i):
                other = robots[j]
                if other is None:
                    continue
                gap = math.dist(xy, other.start[:2])
                if gap < 2 * ROBOT_RADIUS:
                    self.error(
                        f"robots[{i}].start",
                        f"overlaps robots[{j}] ({other.name!r}): centres {gap:.3f} m apart, "
                        f"need at least {2 * ROBOT_RADIUS:g} m",
                    )
            for k, obstacle in enumerate(obstacles):
                kind = type(obstacle).__name__.lower()
                if obstacle.contains(xy):
                    self.error(f"robots[{i}].start", f"inside obstacles[{k}] ({kind}){_SOLID}")
                elif (d := obstacle.distance(xy)) <= ROBOT_RADIUS:
                    self.error(
                        f"robots[{i}].start",
                        f"touches obstacles[{k}] ({kind}): centre {d:.3f} m from it, "
                        f"need more than {ROBOT_RADIUS:g} m",
                    )
                if obstacle.contains(r.goal) and not obstacle.contains(xy):
                    self.error(f"robots[{i}].goal", f"inside obstacles[{k}] ({kind}){_SOLID}")


# ---------------------------------------------------------------------------
# Writing
# ---------------------------------------------------------------------------


def _toml_value(value: Any) -> str:
    if isinstance(value, bool):
        return "true" if value else "false"
    if isinstance(value, int | float):
        return repr(value) if isinstance(value, int) else _float(value)
    if isinstance(value, str):
        return '"' + value.replace("\\", "\\\\").replace('"', '\\"').replace("\n", "\\n") + '"'
    if isinstance(value, list | tuple):
        return "[" + ", ".join(_toml_value(v) for v in value) + "]"
    if isinstance(value, dict):
        return "{ " + ", ".join(f"{k} = {_toml_value(v)}" for k, v in value.items()) + " }"
    raise TypeError(f"cannot write {type(value).__name__} to TOML")


def _float(x: float) -> str:
    text = repr(float(x))
    return text if any(c in text for c in ".en") else text + ".0"


def lidar_table(lidar: LidarConfig) -> dict[str, Any]:
    """The ``[lidar]`` table that parses back to ``lidar``: fault keys only when they matter.

    Rays, range and period always; ``model`` when set, then each fault rate that
    differs from what the model (or the default 0) gives; ``delay`` and ``seed``
    when not the defaults.
    """
    table: dict[str, Any] = {
        "rays": lidar.rays,
        "range": float(lidar.range),
        "period": float(lidar.period),
    }
    implied = LIDAR_MODELS.get(lidar.model, {}) if lidar.model is not None else {}
    if lidar.model is not None:
        table["model"] = lidar.model
    for key in _FAULT_RATES:
        value = float(getattr(lidar, key))
        if value != implied.get(key, 0.0):
            table[key] = value
    if lidar.delay != 0:
        table["delay"] = float(lidar.delay)
    if lidar.seed != 0:
        table["seed"] = lidar.seed
    return table


def scenario_to_toml(scenario: Scenario) -> str:
    """TOML text that :func:`parse_scenario` reads back to an equal scenario."""
    return _to_toml(scenario, lidar_table(scenario.lidar))


def _to_toml(scenario: Scenario, lidar: Mapping[str, Any]) -> str:
    """``scenario`` as TOML with ``lidar`` as its ``[lidar]`` table."""
    lines = [f"name = {_toml_value(scenario.name)}"]
    if scenario.description:
        lines.append(f"description = {_toml_value(scenario.description)}")
    lines += [f"duration = {_float(scenario.duration)}", f"dt = {_float(scenario.dt)}", ""]
    lines.append("[lidar]")
    lines += [f"{k} = {_toml_value(v)}" for k, v in lidar.items()]
    lines.append("")
    if scenario.filter:
        lines.append("[filter]")
        lines += [f"{k} = {_toml_value(v)}" for k, v in scenario.filter.items()]
        lines.append("")
    if scenario.actuator:
        lines.append("[actuator]")
        lines += [f"{k} = {_toml_value(v)}" for k, v in scenario.actuator.items()]
        lines.append("")
    for o in scenario.obstacles:
        lines.append("[[obstacles]]")
        if isinstance(o, Polygon):
            lines.append(f"polygon = {_toml_value([list(v) for v in o.vertices])}")
        elif isinstance(o, Circle):
            lines.append(f"circle = {_toml_value({'center': list(o.center), 'radius': o.radius})}")
        else:
            lines.append(f"segment = {_toml_value([list(o.a), list(o.b)])}")
        lines.append("")
    for r in scenario.robots:
        lines += [
            "[[robots]]",
            f"name = {_toml_value(r.name)}",
            f"start = {_toml_value(list(r.start))}",
            f"goal = {_toml_value(list(r.goal))}",
        ]
        if r.filter:
            lines.append(f"filter = {_toml_value(r.filter)}")
        if r.actuator:
            lines.append(f"actuator = {_toml_value(r.actuator)}")
        lines.append("")
    e = scenario.expect
    if e.reach_all_within is not None or e.max_contacts is not None:
        lines.append("[expect]")
        if e.reach_all_within is not None:
            lines.append(f"reach_all_within = {_float(e.reach_all_within)}")
        if e.max_contacts is not None:
            lines.append(f"max_contacts = {e.max_contacts}")
        lines.append("")
    return "\n".join(lines)


# ---------------------------------------------------------------------------
# Generated scenarios
# ---------------------------------------------------------------------------

#: The moving-robot parameter set (docs/algorithm.md section 9; the four-robot swap).
MOVING_FILTER: dict[str, Any] = {
    "variant": "ce-cbf",
    "speed_limit": 0.28284271247461906,
    "k_abs": 0.14,
    "gp_length_scale": 0.18,
    "offset": 0.4,
    "h_c0": 0.9,
}


def swap_scenario_toml(
    n: int,
    radius: float,
    perturb: float = 0.0,
    seed: int = 0,
    *,
    name: str | None = None,
    duration: float | None = None,
    filter: Mapping[str, Any] | None = None,
) -> str:
    """TOML of ``n`` robots on a circle of ``radius`` (m), each going to the antipode.

    Robot ``k`` (named ``tb<k>``) sits at angle ``pi/2 + 2 pi k / n``, facing the
    centre; its goal is the antipode of its *unperturbed* start. ``perturb`` (m)
    moves each start by a random vector of length at most ``perturb`` (uniform
    in the disc, from ``numpy.random.default_rng(seed)``), which breaks the
    symmetry of the swap. ``n = 4, radius = 0.75`` is the paper's four-robot swap.

    ``duration`` defaults to the time to cross at 0.2 m/s, times 3, at least
    20 s, rounded up to 5 s. ``filter`` defaults to :data:`MOVING_FILTER`.

    Raises:
        ScenarioError: the robots would overlap at the start (too small a
            radius for ``n``, or too large a perturbation), or bad arguments.
    """
    errors = []
    if not isinstance(n, int) or n < 1:
        errors.append(f"n: expected a whole number >= 1, got {n!r}")
    if not (isinstance(radius, int | float) and math.isfinite(radius) and radius > 0):
        errors.append(f"radius: expected a number > 0, got {radius!r}")
    if not (isinstance(perturb, int | float) and math.isfinite(perturb) and perturb >= 0):
        errors.append(f"perturb: expected a number >= 0, got {perturb!r}")
    if errors:
        raise ScenarioError(errors, source="swap generator")
    if n > 1:
        spacing = 2 * radius * math.sin(math.pi / n)
        needed = 2 * ROBOT_RADIUS + 2 * perturb
        if spacing < needed:
            least = needed / (2 * math.sin(math.pi / n))
            raise ScenarioError(
                [
                    f"radius: {n} robots on a circle of {radius:g} m are {spacing:.3f} m apart, "
                    f"need {needed:.3f} m (with perturb {perturb:g}); use --radius >= {least:.3f}"
                ],
                source="swap generator",
            )
    rng = np.random.default_rng(seed)
    if duration is None:
        duration = 5.0 * math.ceil(max(20.0, 3 * 2 * radius / 0.2) / 5.0)
    description = f"{n} robots on a circle of radius {radius:g} m swap to the antipodes"
    if perturb:
        description += f" (starts perturbed by up to {perturb:g} m, seed {seed})"
    lines = [
        f"name = {_toml_value(name or f'swap{n}')}",
        f"description = {_toml_value(description)}",
        f"duration = {_float(duration)}",
        "dt = 0.02",
        "",
        "[filter]",
        *(f"{k} = {_toml_value(v)}" for k, v in (filter or MOVING_FILTER).items()),
        "",
    ]
    for k in range(n):
        angle = math.pi / 2 + 2 * math.pi * k / n
        x, y = radius * math.cos(angle), radius * math.sin(angle)
        dx = dy = 0.0
        if perturb:
            rho = perturb * math.sqrt(rng.uniform())
            phi = rng.uniform(0.0, 2 * math.pi)
            dx, dy = rho * math.cos(phi), rho * math.sin(phi)
        x, y = _clean(x), _clean(y)
        heading = math.atan2(0.0 - y, 0.0 - x)  # 0.0 - y: no -0.0, so pi not -pi
        start = [_clean(x + dx), _clean(y + dy), heading]
        goal = [_clean(-x), _clean(-y)]
        lines += [
            "[[robots]]",
            f'name = "tb{k}"',
            f"start = {_toml_value(start)}",
            f"goal = {_toml_value(goal)}",
            "",
        ]
    text = "\n".join(lines)
    parse_scenario(text, source="swap generator")  # validate before handing out
    return text


def _clean(x: float) -> float:
    """Round to 1e-12 m so that e.g. cos(pi/2) prints as 0.0, not 6e-17."""
    return round(x, 12) + 0.0
