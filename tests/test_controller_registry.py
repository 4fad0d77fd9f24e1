"""The controller registry: built-ins, module:Class and entry points; parameters checked
before anything starts, with the controller's name and the accepted keys."""

from __future__ import annotations

import doctest
import importlib
import sys

import pytest

from agents import builtin, controller, registry
from agents.controller import ControllerError, Observation
from schemas.scenario import ScenarioError, load_scenario
from tools.launch import controllers as tool_controllers
from world import outcome


@pytest.mark.parametrize(
    "module", [controller, builtin, registry, outcome, tool_controllers], ids=lambda m: m.__name__
)
def test_the_documented_examples_run(module):
    result = doctest.testmod(module, optionflags=doctest.ELLIPSIS)
    assert result.failed == 0 and result.attempted > 0


@pytest.mark.parametrize("name", ["ce-cbf", "ce-cbf-paper", "circulation", "cbf-qp"])
def test_every_builtin_variant_is_a_registry_entry(name):
    c = registry.build(name, {"k_abs": 0.1})
    assert isinstance(c, controller.Controller)
    assert c.params.variant == name and c.params.k_abs == 0.1


def test_a_class_on_the_python_path_is_found_as_module_colon_class():
    c = registry.build("tests.plugins.faulty:Straight", {"speed": 0.3})
    c.reset(seed=4)
    cmd = c.step(Observation.example())
    assert (cmd.v, cmd.omega, c.seeds) == (0.3, 0.0, [4])


def test_an_unknown_parameter_is_refused_with_the_accepted_keys():
    with pytest.raises(ControllerError) as err:
        registry.build("tests.plugins.faulty:Straight", {"sped": 0.3})
    text = str(err.value)
    assert "'tests.plugins.faulty:Straight'" in text and "'sped'" in text and "speed" in text


def test_an_ill_typed_parameter_is_refused_naming_the_type():
    with pytest.raises(ControllerError, match="parameter 'gain' must be a float, got 'fast'"):
        registry.build("tests.plugins.faulty:NeedsGain", {"gain": "fast"})
    with pytest.raises(ControllerError, match="'label' must be a str"):
        registry.build("tests.plugins.faulty:NeedsGain", {"gain": 1, "label": 3})


def test_a_missing_required_parameter_is_refused():
    with pytest.raises(ControllerError, match="missing required parameter.*'gain'"):
        registry.build("tests.plugins.faulty:NeedsGain", {})


def test_a_value_the_constructor_refuses_is_reported_as_the_controllers_error():
    with pytest.raises(ControllerError, match="NeedsGain.*gain must be >= 0"):
        registry.build("tests.plugins.faulty:NeedsGain", {"gain": -1.0})


def test_a_builtin_out_of_range_value_names_the_range():
    with pytest.raises(ControllerError, match=r"'ce-cbf'.*h_c0 must be in \(0, 1\]"):
        registry.build("ce-cbf", {"h_c0": 2.0})


def test_an_object_without_step_is_not_a_controller():
    with pytest.raises(ControllerError, match="has no step"):
        registry.build("tests.plugins.faulty:NotAController")


@pytest.mark.parametrize(
    ("name", "match"),
    [
        ("nope", "unknown controller 'nope'; known: ce-cbf"),
        ("no_such_module_xyz:Thing", "cannot import 'no_such_module_xyz'.*PYTHONPATH"),
        ("tests.plugins.faulty:Missing", "has no 'Missing'"),
        ("tests.plugins.faulty:", "module.path:ClassName"),
    ],
)
def test_a_controller_that_cannot_be_found_says_how_to_fix_it(name, match):
    with pytest.raises(ControllerError, match=match):
        registry.resolve(name)


def test_an_installed_entry_point_is_found_by_its_name(tmp_path, monkeypatch):
    # A real distribution on the path, as pip would install it: its metadata names the class.
    (tmp_path / "my_ctrl.py").write_text(
        "from agents.controller import Command\n"
        "class Mine:\n"
        "    def __init__(self, *, gain: float = 1.0):\n"
        "        self.gain = gain\n"
        "    def reset(self, *, seed): pass\n"
        "    def step(self, obs): return Command(v=0.0, omega=self.gain)\n"
    )
    info = tmp_path / "my_ctrl-1.0.dist-info"
    info.mkdir()
    (info / "METADATA").write_text("Metadata-Version: 2.1\nName: my-ctrl\nVersion: 1.0\n")
    (info / "entry_points.txt").write_text("[zencbf.controllers]\nmine = my_ctrl:Mine\n")
    monkeypatch.syspath_prepend(str(tmp_path))
    importlib.invalidate_caches()
    assert "mine" in registry.known_names()
    c = registry.build("mine", {"gain": 2.0})
    assert c.step(Observation.example()).omega == 2.0
    sys.modules.pop("my_ctrl", None)


def test_variant_on_the_command_line_keeps_only_the_parameters_the_new_controller_takes():
    tables = {"tb0": {"variant": "ce-cbf", "k_abs": 0.1}, "tb1": {"k_abs": 0.1}}
    out, notes = registry.select(
        tables, variant="tests.plugins.faulty:Straight", sets={"speed": 0.2}
    )
    assert out["tb0"] == {"variant": "tests.plugins.faulty:Straight", "speed": 0.2}
    assert notes and "k_abs" in notes[0] and "not used" in notes[0]


def test_builtin_to_builtin_keeps_every_parameter():
    out, notes = registry.select({"tb0": {"k_abs": 0.1}}, variant="cbf-qp")
    assert out["tb0"] == {"variant": "cbf-qp", "k_abs": 0.1} and notes == []


def test_a_scenario_with_a_bad_parameter_is_refused_before_anything_starts():
    with pytest.raises(ScenarioError) as err:
        tool_controllers.with_controllers(load_scenario("swap4"), sets={"k_abz": 1})
    lines = err.value.errors
    assert len(lines) == 4 and lines[0].startswith("robots[0] (tb0).filter: controller 'ce-cbf'")
    assert "k_abz" in lines[0] and "accepted:" in lines[0]


def test_set_values_are_read_as_json_else_kept_as_text():
    assert registry.parse_set("k_abs=0.1") == ("k_abs", 0.1)
    assert registry.parse_set("label=fast") == ("label", "fast")
    assert registry.parse_set("flag=true") == ("flag", True)
    with pytest.raises(ValueError, match="NAME=VALUE"):
        registry.parse_set("k_abs")


def test_the_builtin_controllers_are_the_filters_variants():
    from agents.params import VARIANTS

    assert set(registry.builtin_names()) == set(VARIANTS)
    assert registry.builtin_names()[0] == registry.DEFAULT


@pytest.mark.parametrize(("name", "value"), [("robot_radius", 0.15), ("lookahead", 0.1)])
def test_a_builtin_refuses_a_body_other_than_the_robots(name, value):
    with pytest.raises(ControllerError, match=rf"{name} = {value:g} m differs from the robots'"):
        registry.build("ce-cbf", {name: value})
