"""Scenario files are validated before anything starts; every error names its key path."""

from __future__ import annotations

import pytest

from schemas.scenario import ScenarioError, parse_scenario

ROBOT = """
[[robots]]
name = "tb0"
start = [0.0, 0.0, 0.0]
goal = [1.0, 0.0]
"""


def scenario_text(head: str = "", robots: str = ROBOT, tail: str = "") -> str:
    return f'name = "t"\nduration = 10.0\n{head}\n{tail}\n{robots}'


def errors_of(text: str) -> list[str]:
    with pytest.raises(ScenarioError) as info:
        parse_scenario(text, source="test.toml")
    assert "test.toml" in str(info.value)
    return info.value.errors


def test_a_minimal_scenario_parses_with_defaults():
    s = parse_scenario(scenario_text(), source="test.toml")
    assert (s.dt, s.lidar.rays, s.lidar.range, s.lidar.period) == (0.02, 360, 0.5, 0.02)
    assert s.robots[0].start == (0.0, 0.0, 0.0)
    assert s.expect.reach_all_within is None and s.expect.max_contacts is None


def test_invalid_toml_is_reported_as_scenario_error():
    assert "invalid TOML" in errors_of("name = ")[0]


def test_missing_required_key_is_named():
    assert any(e.startswith("duration: missing") for e in errors_of('name = "t"\n' + ROBOT))


def test_start_with_wrong_length_names_robot_index():
    robots = ROBOT + '[[robots]]\nname = "tb1"\nstart = [1.0, 1.0]\ngoal = [0.0, 0.0]\n'
    (error,) = errors_of(scenario_text(robots=robots))
    assert error == "robots[1].start: expected [x, y, heading] of 3 numbers, got 2"


def test_unknown_top_level_key_is_reported():
    (error,) = errors_of(scenario_text(head="speed = 3"))
    assert error.startswith("speed: unknown key")


def test_unknown_nested_key_is_reported_with_its_path():
    (error,) = errors_of(scenario_text(tail="[lidar]\nrayz = 10"))
    assert error.startswith("lidar.rayz: unknown key")


def test_unknown_robot_key_is_reported_with_its_path():
    (error,) = errors_of(scenario_text(robots=ROBOT + "colour = 'red'\n"))
    assert error.startswith("robots[0].colour: unknown key")


def test_non_number_duration_is_reported():
    (error,) = errors_of('name = "t"\nduration = "long"\n' + ROBOT)
    assert error.startswith("duration: expected a number")


def test_nonpositive_dt_is_reported():
    assert errors_of(scenario_text(head="dt = 0.0"))[0].startswith("dt: must be > 0")


def test_lidar_period_must_be_a_multiple_of_dt():
    (error,) = errors_of(scenario_text(tail="[lidar]\nperiod = 0.03"))
    assert error.startswith("lidar.period: 0.03 s is not a whole multiple of dt")


def test_overlapping_starts_are_reported():
    robots = ROBOT + '[[robots]]\nname = "tb1"\nstart = [0.15, 0.0, 0.0]\ngoal = [2.0, 0.0]\n'
    (error,) = errors_of(scenario_text(robots=robots))
    assert error.startswith("robots[1].start: overlaps robots[0] ('tb0')")


def test_start_touching_an_obstacle_is_reported():
    (error,) = errors_of(scenario_text(tail="[[obstacles]]\nsegment = [[0.1, -1.0], [0.1, 1.0]]"))
    assert error.startswith("robots[0].start: touches obstacles[0] (segment)")


def test_start_inside_a_polygon_is_reported():
    square = "[[obstacles]]\npolygon = [[-1.0, -1.0], [1.0, -1.0], [1.0, 1.0], [-1.0, 1.0]]"
    (error,) = errors_of(scenario_text(tail=square))
    assert error.startswith("robots[0].start: inside obstacles[0] (polygon)")


def test_goal_inside_a_circle_is_reported():
    (error,) = errors_of(
        scenario_text(tail="[[obstacles]]\ncircle = { center = [1.0, 0.0], radius = 0.3 }")
    )
    assert error.startswith("robots[0].goal: inside obstacles[0] (circle)")


def test_duplicate_robot_names_are_reported():
    robots = ROBOT + '[[robots]]\nname = "tb0"\nstart = [1.0, 1.0, 0.0]\ngoal = [0.0, 0.0]\n'
    (error,) = errors_of(scenario_text(robots=robots))
    assert error.startswith("robots[1].name: duplicate name 'tb0'")


def test_invalid_robot_name_is_reported():
    (error,) = errors_of(scenario_text(robots=ROBOT.replace('"tb0"', '"TB-0"')))
    assert error.startswith("robots[0].name: invalid name 'TB-0'")


def test_reserved_robot_name_is_reported():
    (error,) = errors_of(scenario_text(robots=ROBOT.replace('"tb0"', '"world"')))
    assert error.startswith("robots[0].name: 'world' is reserved")


def test_obstacle_needs_exactly_one_kind():
    both = (
        "[[obstacles]]\nsegment = [[5.0, 0.0], [6.0, 0.0]]\n"
        "circle = { center = [5.0, 5.0], radius = 0.1 }"
    )
    (error,) = errors_of(scenario_text(tail=both))
    assert error.startswith("obstacles[0]: needs exactly one of polygon, circle, segment")


def test_polygon_vertex_error_names_the_vertex():
    bad = "[[obstacles]]\npolygon = [[5.0, 0.0], [6.0, 0.0], [6.0]]"
    (error,) = errors_of(scenario_text(tail=bad))
    assert error.startswith("obstacles[0].polygon: vertex [2]: expected [x, y] of 2 numbers")


def test_a_variant_that_is_not_a_name_is_reported_under_filter_variant():
    (error,) = errors_of(scenario_text(tail="[filter]\nvariant = 3"))
    assert error.startswith("filter.variant: expected a controller name")


def test_a_robot_filter_that_is_not_a_table_is_reported_under_the_robot():
    (error,) = errors_of(scenario_text(robots=ROBOT + "filter = 1\n"))
    assert error.startswith("robots[0].filter: expected a table")


def test_controller_parameters_are_left_for_the_controller_to_judge():
    # The world cannot know a plug-in's parameters: tools.launch.controllers checks them.
    s = parse_scenario(
        scenario_text(tail="[filter]\nvariant = 'my_mod:Mine'\ngain = 2"), source="t"
    )
    assert s.robot_params("tb0") == {"variant": "my_mod:Mine", "gain": 2}


def test_negative_max_contacts_is_reported():
    (error,) = errors_of(scenario_text(tail="[expect]\nmax_contacts = -1"))
    assert error.startswith("expect.max_contacts: expected a whole number >= 0")


def test_all_problems_are_reported_together():
    text = 'name = "t"\nduration = -1.0\ndt = 0.0\n' + ROBOT.replace('"tb0"', '"world"')
    assert len(errors_of(text)) == 3


def test_robot_params_merge_scenario_filter_with_overrides():
    robots = ROBOT + 'filter = { variant = "cbf-qp" }\n'
    s = parse_scenario(
        scenario_text(tail="[filter]\nk_abs = 0.1\nvariant = 'ce-cbf'", robots=robots), source="t"
    )
    assert s.robot_params("tb0") == {"k_abs": 0.1, "variant": "cbf-qp"}


def test_with_overrides_replaces_variant_everywhere_and_round_trips():
    robots = ROBOT + 'filter = { variant = "cbf-qp", k_abs = 0.1 }\n'
    s = parse_scenario(
        scenario_text(tail="[filter]\nvariant = 'ce-cbf'", robots=robots), source="t"
    )
    changed = s.with_overrides(duration=3.0, variant="circulation")
    assert changed.duration == 3.0
    assert changed.robot_params("tb0") == {"variant": "circulation", "k_abs": 0.1}
    assert parse_scenario(changed.source_text, source="again") == changed


def test_with_overrides_rejects_an_invalid_duration():
    s = parse_scenario(scenario_text(), source="t")
    with pytest.raises(ScenarioError, match="duration: must be > 0"):
        s.with_overrides(duration=0.0)
