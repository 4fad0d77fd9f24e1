"""The circle-swap generator: antipodal goals, bounded seeded perturbation, valid output."""

from __future__ import annotations

import math

import numpy as np
import pytest

from schemas.scenario import ScenarioError, parse_scenario
from tools.launch.scenario_gen import swap_scenario_toml


def swap(*args, **kwargs):
    return parse_scenario(swap_scenario_toml(*args, **kwargs), source="gen")


def test_goals_are_antipodal_to_the_starts():
    s = swap(6, 1.2)
    for r in s.robots:
        assert r.goal == pytest.approx((-r.start[0], -r.start[1]), abs=1e-12)
        assert math.hypot(*r.start[:2]) == pytest.approx(1.2)


def test_robots_face_the_centre():
    for r in swap(5, 1.0).robots:
        x, y, heading = r.start
        assert (math.cos(heading), math.sin(heading)) == pytest.approx((-x, -y), abs=1e-12)


def test_four_robots_at_075_are_the_paper_swap():
    s = swap(4, 0.75)
    assert [r.start[:2] for r in s.robots] == [(0.0, 0.75), (-0.75, 0.0), (0.0, -0.75), (0.75, 0.0)]


def test_perturbation_is_bounded_and_goals_stay_put():
    plain, moved = swap(10, 1.5), swap(10, 1.5, perturb=0.1, seed=4)
    shifts = [
        math.dist(a.start[:2], b.start[:2]) for a, b in zip(plain.robots, moved.robots, strict=True)
    ]
    assert max(shifts) <= 0.1 and min(shifts) > 0
    assert [r.goal for r in plain.robots] == [r.goal for r in moved.robots]


def test_same_seed_gives_the_same_scenario_and_another_seed_does_not():
    assert swap_scenario_toml(7, 1.0, 0.05, 1) == swap_scenario_toml(7, 1.0, 0.05, 1)
    assert swap_scenario_toml(7, 1.0, 0.05, 1) != swap_scenario_toml(7, 1.0, 0.05, 2)


def test_too_small_a_circle_is_refused_with_the_least_radius():
    with pytest.raises(ScenarioError, match=r"use --radius >= 0\.386"):
        swap_scenario_toml(12, 0.3)


def test_generated_starts_do_not_overlap():
    s = swap(12, 0.4, perturb=0.0)
    p = np.array([r.start[:2] for r in s.robots])
    d = np.hypot(*(p[:, None] - p[None]).transpose(2, 0, 1))
    assert d[~np.eye(12, dtype=bool)].min() >= 0.2
