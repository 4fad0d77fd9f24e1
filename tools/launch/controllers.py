"""Controllers for a whole scenario: ``--variant`` and ``--set`` applied, every robot's
controller found and its parameters checked before any process starts.

>>> from schemas.scenario import load_scenario
>>> sc, notes = with_controllers(load_scenario("swap4"), variant="cbf-qp", sets={"k_abs": 0.1})
>>> sc.robot_params("tb0")["variant"], sc.robot_params("tb0")["k_abs"], notes
('cbf-qp', 0.1, [])
"""

from __future__ import annotations

from collections.abc import Mapping
from typing import Any

from agents import registry
from agents.controller import ControllerError
from schemas.scenario import Scenario, ScenarioError


def with_controllers(
    scenario: Scenario,
    *,
    variant: str | None = None,
    sets: Mapping[str, Any] | None = None,
) -> tuple[Scenario, list[str]]:
    """``scenario`` with ``variant`` for every robot and ``sets`` applied, checked.

    Returns the scenario (unchanged when neither is given, but checked all the same)
    and notes on scenario parameters dropped because the new controller does not take
    them (:func:`agents.registry.select`).

    Raises:
        ScenarioError: a controller cannot be found or built with its parameters; one
            line per robot, naming the controller and the accepted keys.
    """
    tables = {name: scenario.robot_params(name) for name in scenario.robot_names()}
    try:
        selected, notes = registry.select(tables, variant=variant, sets=sets)
    except ControllerError as exc:
        raise ScenarioError([f"--variant: {exc}"], source=scenario.name) from None
    errors = registry.check_tables(selected)
    if errors:
        index = {n: i for i, n in enumerate(scenario.robot_names())}
        raise ScenarioError(
            [f"robots[{index[robot]}] ({robot}).filter: {msg}" for robot, msg in errors],
            source=scenario.name,
        )
    if variant is None and not sets:
        return scenario, notes
    return scenario.with_overrides(robot_filters=selected), notes
