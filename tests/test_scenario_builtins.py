"""The built-in scenarios load and are the published ones (docs/algorithm.md section 9)."""

from __future__ import annotations

import math

import pytest

from agents.params import FilterParams
from schemas.scenario import (
    Polygon,
    ScenarioError,
    builtin_names,
    load_scenario,
    parse_scenario,
    scenario_to_toml,
)
from tools.launch.scenario_gen import swap_scenario_toml

U_M = 0.2 * math.sqrt(2)


def test_builtins_include_the_required_scenarios():
    assert {"nonconvex", "swap4", "headon2", "corridor", "swap8"} <= set(builtin_names())


@pytest.mark.parametrize("name", builtin_names())
def test_builtin_loads_and_its_name_matches_its_file(name):
    s = load_scenario(name)
    assert s.name == name
    assert [r.name for r in s.robots] == [f"tb{k}" for k in range(len(s.robots))]


@pytest.mark.parametrize("name", builtin_names())
def test_builtin_round_trips_through_toml(name):
    s = load_scenario(name)
    assert parse_scenario(scenario_to_toml(s), source=name) == s


def test_nonconvex_is_the_published_trap():
    s = load_scenario("nonconvex")
    (cup,) = s.obstacles
    assert isinstance(cup, Polygon) and len(cup.vertices) == 12
    assert cup.vertices[0] == (-1.0, 0.6) and cup.vertices[-1] == (-0.8, 0.6)
    (tb0,) = s.robots
    assert tb0.start == (-1.2, 0.0, 0.0) and tb0.goal == (1.2, 0.0)
    assert s.filter["speed_limit"] == pytest.approx(U_M, abs=1e-15)
    assert (s.filter["k_abs"], s.filter["gp_length_scale"]) == (0.2, 0.14)
    assert (s.filter["offset"], s.filter["h_c0"], s.duration) == (0.3, 0.8, 60.0)
    assert (s.expect.reach_all_within, s.expect.max_contacts) == (45.0, 0)


def test_swap4_is_the_published_swap():
    s = load_scenario("swap4")
    starts = [r.start[:2] for r in s.robots]
    assert starts == [(0.0, 0.75), (-0.75, 0.0), (0.0, -0.75), (0.75, 0.0)]
    headings = [r.start[2] for r in s.robots]
    assert headings == pytest.approx([-math.pi / 2, 0.0, math.pi / 2, math.pi], abs=1e-15)
    assert [r.goal for r in s.robots] == [starts[2], starts[3], starts[0], starts[1]]
    assert s.filter["k_abs"] == pytest.approx(0.7 * U_M / math.sqrt(2))
    assert "gp_length_scale" not in s.filter  # the variant's own: 0.18 m published
    paper = FilterParams.from_mapping({**s.filter, "variant": "ce-cbf-paper"})
    assert (paper.length_scale, paper.offset, paper.h_c0) == (0.18, 0.4, 0.9)
    assert (s.duration, s.expect.reach_all_within, s.expect.max_contacts) == (20.0, 15.0, 0)


def test_swap8_is_what_the_generator_makes():
    generated = parse_scenario(swap_scenario_toml(8, 1.0), source="gen")
    assert load_scenario("swap8").robots == generated.robots


def test_load_scenario_reads_a_file(tmp_path):
    path = tmp_path / "mine.toml"
    path.write_text(swap_scenario_toml(3, 0.5, name="mine"))
    assert load_scenario(str(path)).name == "mine"


def test_load_scenario_names_the_builtins_when_nothing_matches():
    with pytest.raises(ScenarioError, match="not a built-in.*swap4"):
        load_scenario("no_such_scenario")
