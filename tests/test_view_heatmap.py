"""The GP heat map: red unsafe (h < 0), white boundary, green safe; the right way up."""

from __future__ import annotations

import numpy as np

from agents.params import FilterParams
from schemas.messages import StaticMap
from tools.viewer.heatmap import GREEN, RED, HeatGrid, heat_image, safety_colors
from tools.viewer.model import RunState


def test_negative_h_is_red_zero_is_white_positive_is_green():
    c = safety_colors(np.array([-1.0, 0.0, 1.0]), vmax=1.0)
    np.testing.assert_array_equal(c, [RED, [255, 255, 255], GREEN])


def test_the_colour_saturates_beyond_vmax():
    c = safety_colors(np.array([-5.0, 5.0]), vmax=0.5)
    np.testing.assert_array_equal(c, [RED, GREEN])


def test_grid_row_zero_is_the_top_of_the_image():
    q = HeatGrid(center=(0.0, 0.0), half_width=1.0, n=4).queries()
    assert q[0, 1] > q[-1, 1] and q[0, 0] < q[3, 0]


def test_the_map_is_red_at_a_detected_point_and_green_far_from_it():
    grid = HeatGrid(center=(0.0, 0.0), half_width=1.0, n=21)  # cell 10 is the centre
    img = heat_image(np.array([[0.0, 0.0]]), grid, params=FilterParams())
    centre, corner = img[10, 10].astype(int), img[0, 0].astype(int)
    assert centre[0] > 180 and centre[1] < 120  # red
    np.testing.assert_array_equal(corner, GREEN)


def test_an_obstacle_above_the_centre_is_red_in_the_upper_half():
    grid = HeatGrid(center=(0.0, 0.0), half_width=1.0, n=20)
    img = heat_image(np.array([[0.0, 0.5]]), grid).astype(int)
    red = img[:, :, 0] > img[:, :, 1] + 50
    assert red[:10].sum() > 0 and red[10:].sum() == 0


def test_without_points_everything_is_safe():
    img = heat_image(np.zeros((0, 2)), HeatGrid((0.0, 0.0), 1.0, 8))
    assert np.all(img == GREEN)


def test_each_robot_gets_its_parameters_and_goal_from_the_map():
    toml = """
name = "t"
duration = 5.0
dt = 0.02
[filter]
gp_length_scale = 0.2
[[robots]]
name = "a"
start = [0.0, 0.0, 0.0]
goal = [1.0, 0.0]
[[robots]]
name = "b"
start = [0.0, 1.0, 0.0]
goal = [1.0, 1.0]
filter = { gp_length_scale = 0.3 }
"""
    state = RunState()
    state.ingest(
        "world",
        "map",
        StaticMap(
            scenario_toml=toml,
            robot_names=["a", "b"],
            robot_goals=np.array([1.0, 0.0, 1.0, 1.0]),
        ),
    )
    assert state.params["a"].gp_length_scale == 0.2
    assert state.params["b"].gp_length_scale == 0.3
    assert tuple(state.track("b").goal.at(0.0)[1:]) == (1.0, 1.0)
