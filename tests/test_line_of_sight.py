"""agents.line_of_sight: is the straight way to the goal free of LiDAR returns?"""

import numpy as np
import pytest

from agents.line_of_sight import way_is_clear

CLEAR = 0.15
RANGE = 0.5


def clear(returns, goal, *, start=0j, partial=False):
    pts = np.array(returns, dtype=complex)
    return way_is_clear(pts, start, goal, clearance=CLEAR, max_range=RANGE, partial=partial)


def test_a_return_beside_the_way_but_outside_the_body_leaves_it_clear():
    assert clear([0.2 + 0.16j], 0.3 + 0j)


def test_a_return_within_the_body_radius_of_the_way_blocks_it():
    assert not clear([0.2 + 0.14j], 0.3 + 0j)


def test_a_return_just_beyond_the_goal_blocks_it_when_the_body_would_touch_it():
    assert not clear([0.4 + 0j], 0.3 + 0j)


def test_a_return_behind_the_robot_does_not_block_the_way():
    assert clear([-0.16 + 0j], 0.3 + 0j)


def test_a_goal_whose_way_reaches_beyond_lidar_range_is_never_clear():
    assert not clear([], 0.36 + 0j)


def test_partially_the_way_to_a_far_goal_is_checked_as_far_as_the_lidar_sees():
    assert clear([0.45 + 0.2j], 2.0 + 0j, partial=True)
    assert not clear([0.45 + 0.2j], 2.0 + 0j)  # the whole way: not seen
    assert not clear([0.3 + 0j], 2.0 + 0j, partial=True)


def test_the_frame_does_not_matter():
    rot = np.exp(0.7j)
    for pts, goal in (([0.2 + 0.16j], 0.3 + 0j), ([0.2 + 0.14j], 0.3 + 0j)):
        moved = [p * rot + (1 - 2j) for p in pts]
        assert clear(pts, goal) == clear(moved, goal * rot + (1 - 2j), start=1 - 2j)


@pytest.mark.parametrize("goal", [0j, 0.2 + 0j])
def test_a_goal_at_the_robot_is_clear_unless_a_return_is_within_the_body(goal):
    assert clear([0.5 + 0j], 0j)
    assert not clear([0.1 + 0j], 0j)
