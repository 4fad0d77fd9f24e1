"""tools/launch/local.py: a scenario in one process, the stack's loop without Zenoh."""

from __future__ import annotations

import pytest

from schemas.scenario import ScenarioError, load_scenario, parse_scenario
from tests.plugins.faulty import Straight
from tools.launch.controllers import with_controllers
from tools.launch.local import run_local

PLUGIN_SCENE = """
name = "mine"
duration = 2.0
[filter]
variant = "tests.plugins.faulty:Straight"
speed = 0.05
[[robots]]
name = "tb0"
start = [0.0, 0.0, 0.0]
goal = [1.0, 0.0]
[[robots]]
name = "tb1"
start = [0.0, 1.0, 0.0]
goal = [1.0, 1.0]
filter = { variant = "tests.plugins.faulty:RaisesEvery", every = 10 }
"""


def test_two_runs_of_a_scene_give_the_same_summary():
    a, b = run_local(load_scenario("headon2")), run_local(load_scenario("headon2"))
    for key in ("success", "sim_s", "contacts", "all_reached_at"):
        assert a[key] == b[key]
    assert [r["t_reach"] for r in a["robots"]] == [r["t_reach"] for r in b["robots"]]


def test_a_scenario_file_can_name_plug_ins_per_robot():
    summary = run_local(parse_scenario(PLUGIN_SCENE, source="t"))
    tb0, tb1 = summary["robots"]
    assert (tb0["variant"], tb1["variant"]) == (
        "tests.plugins.faulty:Straight",
        "tests.plugins.faulty:RaisesEvery",
    )
    assert tb0["path_length"] == pytest.approx(0.05 * 2.0, abs=0.002)
    assert (tb0["controller_faults"], tb1["controller_faults"]) == (0, 10)  # 100 steps


def test_every_step_reaches_the_hook_with_its_observation():
    seen = []
    run_local(
        parse_scenario(PLUGIN_SCENE, source="t"),
        on_step=lambda tick, robot, obs, cmd: seen.append((tick, robot, obs.dt, cmd.v)),
    )
    assert seen[0] == (0, "tb0", 0.0, 0.05)
    assert seen[2][2] == pytest.approx(0.02)  # tb0's second step: dt from the stamps


def test_the_controllers_are_reset_with_the_seeds_given():
    ctrl = Straight()
    scene = parse_scenario(PLUGIN_SCENE, source="t")
    run_local(scene, controllers={"tb0": ctrl}, seeds={"tb0": 5, "tb1": 6})
    assert ctrl.seeds == [5]


def test_a_plug_in_whose_constructor_fails_is_refused_before_the_run():
    bad = PLUGIN_SCENE.replace("speed = 0.05", "speed = 'fast'")
    with pytest.raises(ScenarioError, match=r"robots\[0\] \(tb0\)\.filter: .*'speed' must be"):
        with_controllers(parse_scenario(bad, source="t"))
