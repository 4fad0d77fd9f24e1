"""``predict``: the filter judges safety where its look-ahead point will be when the new
command acts, the point moved by the previous input times ``predict`` seconds."""

import math

import numpy as np
import pytest

from agents import gp
from agents.filter import SafetyFilter
from agents.params import FilterParams
from tests.scans import wall_ahead

RAYS, RANGE = 360, 0.5
POSE, GOAL = (0.0, 0.0, 0.3), (2.0, 0.5)


def h_at(rec, point, p: FilterParams) -> float:
    q = np.asarray(point, dtype=float).reshape(1, 2)
    return float(
        gp.evaluate(
            rec.points, rec.beta, q, length_scale=p.length_scale, robot_radius=p.robot_radius
        )[0]
    )


def two_steps(predict: float):
    p = FilterParams(predict=predict)
    f = SafetyFilter(p, rays=RAYS, max_range=RANGE)
    _, first = f.step(wall_ahead(0.3), POSE, GOAL, dt=0.02)
    _, second = f.step(wall_ahead(0.3), POSE, GOAL, dt=0.02)
    return p, first, second


def lookahead(p: FilterParams) -> np.ndarray:
    return np.array(POSE[:2]) + p.lookahead * np.array([math.cos(POSE[2]), math.sin(POSE[2])])


def test_the_first_step_has_no_previous_input_and_judges_the_measured_point():
    p, first, _ = two_steps(0.5)
    assert first.h == pytest.approx(h_at(first, lookahead(p), p), abs=1e-9)


def test_h_is_taken_where_the_previous_input_carries_the_lookahead_point():
    p, first, second = two_steps(0.5)
    assert np.hypot(*first.u) > 0.01  # the robot was commanded to move
    ahead = lookahead(p) + 0.5 * first.u
    assert second.h == pytest.approx(h_at(second, ahead, p), abs=1e-9)
    assert second.h != pytest.approx(h_at(second, lookahead(p), p), abs=1e-6)


def test_without_prediction_h_is_taken_at_the_measured_point():
    p, _, second = two_steps(0.0)
    assert second.h == pytest.approx(h_at(second, lookahead(p), p), abs=1e-9)


def test_prediction_must_be_a_time_of_zero_or_more():
    with pytest.raises(ValueError, match="predict"):
        FilterParams(predict=-0.1)
