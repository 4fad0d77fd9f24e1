"""ce-cbf's CBF row where obstacles approach (``motion``): ``grad h . u >= c - h - dh/dt``
with dh/dt the fall of h at the look-ahead point since a GP at least
``agents.filter.MOTION_WINDOW`` s old."""

import numpy as np
import pytest

from agents.filter import MOTION_WINDOW, SafetyFilter
from agents.params import FilterParams
from tests.scans import wall_ahead
from tools.launch.controllers import with_controllers
from tools.launch.local import run_local
from tools.suite.families import generate

RAYS, RANGE, DT = 360, 0.5, 0.02


def drive(motion: float, walls: list[float]):
    """A robot held at the origin (heading 0, goal behind the wall) fed one scan per wall
    position, DT s apart; the last step's record."""
    f = SafetyFilter(FilterParams(motion=motion), rays=RAYS, max_range=RANGE)
    rec = None
    for x in walls:
        _, rec = f.step(wall_ahead(x), (0.0, 0.0, 0.0), (2.0, 0.0), dt=DT)
    return rec


def _approach(speed: float) -> list[float]:
    steps = int(MOTION_WINDOW / DT) + 5
    return [0.40 - speed * DT * k for k in range(steps)]


def test_an_approaching_wall_makes_the_robot_back_off_faster_than_a_static_one():
    walls = _approach(0.1)  # 0.1 m/s toward the robot
    moving = drive(1.0, walls)
    static = drive(0.0, walls)
    assert moving.h == static.h  # the same scan, the same GP
    # the static row is grad h . u >= c - h; with motion it asks for more
    up_moving = float(moving.grad_h @ moving.u)
    up_static = float(static.grad_h @ static.u)
    assert up_static == pytest.approx(0.4 - static.h, abs=1e-6)
    assert up_moving > up_static + 0.05


def test_a_receding_wall_does_not_loosen_the_row():
    walls = _approach(-0.1)  # moving away
    moving = drive(1.0, walls)
    static = drive(0.0, walls)
    np.testing.assert_array_equal(moving.u, static.u)


def test_a_wall_that_stands_still_asks_for_nothing_more():
    moving = drive(1.0, [0.3] * 40)
    static = drive(0.0, [0.3] * 40)
    np.testing.assert_allclose(moving.u, static.u, atol=1e-9)


def test_the_paper_variant_ignores_motion():
    walls = _approach(0.1)
    f = SafetyFilter(FilterParams(variant="ce-cbf-paper"), rays=RAYS, max_range=RANGE)
    g = SafetyFilter(FilterParams(variant="ce-cbf-paper", motion=0.0), rays=RAYS, max_range=RANGE)
    for x in walls:
        _, a = f.step(wall_ahead(x), (0.0, 0.0, 0.0), (2.0, 0.0), dt=DT)
        _, b = g.step(wall_ahead(x), (0.0, 0.0, 0.0), (2.0, 0.0), dt=DT)
    np.testing.assert_array_equal(a.u, b.u)


def _traffic(motion: float) -> dict:
    scene, _ = with_controllers(generate("traffic", 3), sets={"motion": motion})
    return run_local(scene)


def test_the_robot_crosses_non_reacting_traffic_without_being_hit():
    summary = _traffic(1.0)
    assert summary["success"] and summary["contacts"] == 0


def test_with_static_obstacles_assumed_the_traffic_hits_the_robot():
    # traffic seed 3 at ell 0.14 m: a car catches the robot from the side while the
    # static row lets it hold its course (docs/filter-history.md)
    assert _traffic(0.0)["contacts"] > 0
