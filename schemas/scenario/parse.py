"""Reading scenario files: TOML text in, a validated :class:`Scenario` out.

Every problem found while parsing is collected and raised together as one
:class:`ScenarioError`, each line naming the key path it concerns, e.g.
``robots[2].start: expected [x, y, heading] of 3 numbers, got 2``. Built-in scenarios
are package data in ``schemas/scenarios/<name>.toml``.
"""

from __future__ import annotations

import importlib.resources
import math
import tomllib
from collections.abc import Mapping
from pathlib import Path
from typing import Any

import numpy as np

from schemas.actuator import ActuatorError
from schemas.actuator import resolve as resolve_actuator
from schemas.robot import ROBOT_RADIUS
from schemas.scenario.model import (
    LIDAR_MODELS,
    NAME_PATTERN,
    RESERVED_NAMES,
    Circle,
    Expect,
    LidarConfig,
    Obstacle,
    Polygon,
    RobotSpec,
    Scenario,
    ScenarioError,
    Segment,
)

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
FAULT_RATES = ("noise", "dropout", "outliers")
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
        for key in FAULT_RATES:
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

