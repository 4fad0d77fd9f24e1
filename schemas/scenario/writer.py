"""Writing scenarios back to TOML that parses to an equal scenario."""

from __future__ import annotations

from collections.abc import Mapping
from typing import Any

from schemas.scenario.model import LIDAR_MODELS, Circle, LidarConfig, Polygon, Scenario
from schemas.scenario.parse import FAULT_RATES

# ---------------------------------------------------------------------------
# Writing
# ---------------------------------------------------------------------------


def toml_value(value: Any) -> str:
    """``value`` (bool, number, string, list, table) as a TOML value."""
    if isinstance(value, bool):
        return "true" if value else "false"
    if isinstance(value, int | float):
        return repr(value) if isinstance(value, int) else toml_float(value)
    if isinstance(value, str):
        return '"' + value.replace("\\", "\\\\").replace('"', '\\"').replace("\n", "\\n") + '"'
    if isinstance(value, list | tuple):
        return "[" + ", ".join(toml_value(v) for v in value) + "]"
    if isinstance(value, dict):
        return "{ " + ", ".join(f"{k} = {toml_value(v)}" for k, v in value.items()) + " }"
    raise TypeError(f"cannot write {type(value).__name__} to TOML")


def toml_float(x: float) -> str:
    """A float as TOML writes it (always with a point or an exponent)."""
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
    for key in FAULT_RATES:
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
    return to_toml(scenario, lidar_table(scenario.lidar))


def to_toml(scenario: Scenario, lidar: Mapping[str, Any]) -> str:
    """``scenario`` as TOML with ``lidar`` as its ``[lidar]`` table."""
    lines = [f"name = {toml_value(scenario.name)}"]
    if scenario.description:
        lines.append(f"description = {toml_value(scenario.description)}")
    lines += [f"duration = {toml_float(scenario.duration)}", f"dt = {toml_float(scenario.dt)}", ""]
    lines.append("[lidar]")
    lines += [f"{k} = {toml_value(v)}" for k, v in lidar.items()]
    lines.append("")
    if scenario.filter:
        lines.append("[filter]")
        lines += [f"{k} = {toml_value(v)}" for k, v in scenario.filter.items()]
        lines.append("")
    if scenario.actuator:
        lines.append("[actuator]")
        lines += [f"{k} = {toml_value(v)}" for k, v in scenario.actuator.items()]
        lines.append("")
    for o in scenario.obstacles:
        lines.append("[[obstacles]]")
        if isinstance(o, Polygon):
            lines.append(f"polygon = {toml_value([list(v) for v in o.vertices])}")
        elif isinstance(o, Circle):
            lines.append(f"circle = {toml_value({'center': list(o.center), 'radius': o.radius})}")
        else:
            lines.append(f"segment = {toml_value([list(o.a), list(o.b)])}")
        lines.append("")
    for r in scenario.robots:
        lines += [
            "[[robots]]",
            f"name = {toml_value(r.name)}",
            f"start = {toml_value(list(r.start))}",
            f"goal = {toml_value(list(r.goal))}",
        ]
        if r.filter:
            lines.append(f"filter = {toml_value(r.filter)}")
        if r.actuator:
            lines.append(f"actuator = {toml_value(r.actuator)}")
        lines.append("")
    e = scenario.expect
    if e.reach_all_within is not None or e.max_contacts is not None:
        lines.append("[expect]")
        if e.reach_all_within is not None:
            lines.append(f"reach_all_within = {toml_float(e.reach_all_within)}")
        if e.max_contacts is not None:
            lines.append(f"max_contacts = {e.max_contacts}")
        lines.append("")
    return "\n".join(lines)

