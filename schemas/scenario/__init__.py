"""Scenario files: TOML in, a validated immutable :class:`Scenario` out, and back.

A scenario is the whole description of a run: the map (obstacles), the robots (start
pose, goal, controller and its parameters, actuator model), timing (``duration``,
``dt``), the LiDAR and what the run is expected to achieve. Units: metres, seconds,
radians. It is a file format both the world and the agents read, so it lives here,
at the bottom of the layers.

Modules, one job each:

* :mod:`schemas.scenario.model`: the model (:class:`Scenario`, :class:`RobotSpec`,
  obstacles, :class:`LidarConfig`, :class:`Expect`, :class:`ScenarioError`).
* :mod:`schemas.scenario.parse`: reading and validating TOML (:func:`parse_scenario`,
  :func:`load_scenario`, the built-ins in ``schemas/scenarios/``).
* :mod:`schemas.scenario.writer`: TOML that parses back to an equal scenario
  (:func:`scenario_to_toml`).

Generators (circle swaps, the suite's families) are tools: :mod:`tools.launch.scenario_gen`
and :mod:`tools.suite.families`.

>>> sc = load_scenario("swap4")
>>> parse_scenario(scenario_to_toml(sc), source="round trip") == sc
True
"""

from schemas.scenario.model import (
    GOAL_MARGIN,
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
from schemas.scenario.parse import builtin_names, load_scenario, parse_scenario
from schemas.scenario.writer import lidar_table, scenario_to_toml

__all__ = [
    "GOAL_MARGIN",
    "LIDAR_MODELS",
    "NAME_PATTERN",
    "RESERVED_NAMES",
    "Circle",
    "Expect",
    "LidarConfig",
    "Obstacle",
    "Polygon",
    "RobotSpec",
    "Scenario",
    "ScenarioError",
    "Segment",
    "builtin_names",
    "lidar_table",
    "load_scenario",
    "parse_scenario",
    "scenario_to_toml",
]
