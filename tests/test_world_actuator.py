"""Actuator limits in the world (world/actuator.py): latency, speed and acceleration limits,
per robot, from the scenario; the ideal model applies commands as they are."""

from __future__ import annotations

import math

import numpy as np
import pytest

from schemas.actuator import ACTUATOR_MODELS, ActuatorConfig
from schemas.scenario import ScenarioError, load_scenario, parse_scenario, scenario_to_toml
from world.actuator import Actuators
from world.sim import Sim

DT = 0.02

ONE_ROBOT = """
name = "one"
duration = 5.0
{actuator}
[[robots]]
name = "tb0"
start = [0.0, 0.0, 0.0]
goal = [3.0, 0.0]
{robot}
"""


def _scenario(actuator: str = "", robot: str = ""):
    return parse_scenario(ONE_ROBOT.format(actuator=actuator, robot=robot), source="one")


def _drive(sim: Sim, v: float, omega: float, ticks: int) -> np.ndarray:
    """(ticks, 2) applied [v, omega] for a constant command."""
    return np.array(
        [sim.step(np.array([[v, omega]] * sim.n)).applied[0].copy() for _ in range(ticks)]
    )


def test_the_default_is_ideal_and_applies_the_commands_as_they_are():
    sim = Sim(load_scenario("swap4"))
    assert sim.actuators.ideal
    cmd = np.array([[0.13, -2.0], [0.0, 0.5], [0.2, 0.0], [-0.1, 4.0]])
    assert np.array_equal(sim.step(cmd).applied, cmd)


def test_latency_delays_every_command_by_whole_ticks():
    sim = Sim(_scenario('[actuator]\nlatency = 0.06'))
    applied = _drive(sim, 0.1, 0.0, 5)[:, 0]
    assert applied.tolist() == [0.0, 0.0, 0.0, 0.1, 0.1]


def test_speed_ramps_at_the_acceleration_limit_and_stops_at_the_speed_limit():
    sim = Sim(_scenario('[actuator]\nv_max = 0.22\naccel_max = 2.5'))
    v = _drive(sim, 0.3, 0.0, 6)[:, 0]
    assert v == pytest.approx([0.05, 0.10, 0.15, 0.20, 0.22, 0.22])
    down = _drive(sim, -1.0, 0.0, 2)[:, 0]
    assert down == pytest.approx([0.17, 0.12])


def test_turn_rate_ramps_at_the_angular_acceleration_limit():
    sim = Sim(_scenario('[actuator]\nomega_max = 2.84\nalpha_max = 3.2'))
    w = _drive(sim, 0.0, 10.0, 50)[:, 1]
    assert w[0] == pytest.approx(3.2 * DT)
    assert w[-1] == pytest.approx(2.84)
    assert np.diff(w).max() <= 3.2 * DT + 1e-12


def test_the_turtlebot3_burger_preset_drives_at_most_0_22_m_per_s():
    sim = Sim(_scenario('[actuator]\nmodel = "turtlebot3-burger"'))
    cfg = sim.actuators.configs[0]
    assert (cfg.v_max, cfg.omega_max) == (0.22, 2.84)
    x0 = sim.poses()[0, 0]
    _drive(sim, 0.3, 0.0, 50)  # 1 s
    moved = sim.poses()[0, 0] - x0
    # two ticks of latency, then 0.05 m/s more per tick up to 0.22 m/s
    assert 0.19 < moved < 0.22


def test_a_robots_own_table_overrides_the_scenarios_key_by_key():
    sc = _scenario(
        '[actuator]\nmodel = "turtlebot3-burger"', 'actuator = { latency = 0.0, v_max = 0.1 }'
    )
    cfg = sc.robot_actuator("tb0")
    assert (cfg.model, cfg.v_max, cfg.latency, cfg.omega_max) == (
        "turtlebot3-burger",
        0.1,
        0.0,
        2.84,
    )


def test_a_model_in_the_robots_table_starts_from_that_preset():
    sc = _scenario('[actuator]\nmodel = "turtlebot3-burger"', 'actuator = { model = "ideal" }')
    assert sc.robot_actuator("tb0").ideal


@pytest.mark.parametrize(
    ("actuator", "robot", "message"),
    [
        ('[actuator]\nmodel = "segway"', "", "actuator.model: unknown model 'segway'"),
        ("[actuator]\nv_max = 0.0", "", "actuator.v_max: must be > 0"),
        ("[actuator]\nlatency = 0.03", "", "actuator.latency: must be a whole multiple of dt"),
        ("[actuator]\nspeed = 1.0", "", "actuator.speed: unknown key"),
        ("", "actuator = { alpha_max = -1.0 }", "robots[0].actuator.alpha_max: must be > 0"),
        ("", 'actuator = "fast"', "robots[0].actuator: expected a table"),
    ],
)
def test_a_broken_actuator_table_is_refused_with_its_key_path(actuator, robot, message):
    with pytest.raises(ScenarioError, match=message.replace("[", r"\[").replace("]", r"\]")):
        _scenario(actuator, robot)


def test_actuator_tables_survive_the_round_trip_through_toml():
    sc = _scenario('[actuator]\nmodel = "turtlebot3-burger"', "actuator = { accel_max = 1.0 }")
    back = parse_scenario(scenario_to_toml(sc), source="back")
    assert back == sc and back.robot_actuator("tb0").accel_max == 1.0


def test_an_override_sets_every_robots_model():
    sc = load_scenario("swap4").with_overrides(actuator={"model": "turtlebot3-burger"})
    assert {sc.robot_actuator(n).model for n in sc.robot_names()} == {"turtlebot3-burger"}


def test_a_teleport_stops_the_robot_and_forgets_the_commands_on_their_way():
    sim = Sim(_scenario('[actuator]\nmodel = "turtlebot3-burger"'))
    _drive(sim, 0.2, 1.0, 20)
    sim.set_pose(0, (1.0, 1.0, 0.0))
    assert sim.step(np.zeros((1, 2))).applied[0].tolist() == [0.0, 0.0]


def test_the_presets_are_complete_models():
    for name, values in ACTUATOR_MODELS.items():
        cfg = ActuatorConfig(model=name, **values)
        assert cfg.ideal == (name == "ideal")
        assert Actuators([cfg], DT).apply(np.zeros((1, 2))).shape == (1, 2)
    assert math.isinf(ACTUATOR_MODELS["ideal"]["v_max"])
