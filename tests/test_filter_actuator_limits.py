"""The filter's QP inside the robot's actuator limits (``omega_max``, ``accel_max``,
``alpha_max``): what it commands is what the robot can drive."""

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from agents import registry
from agents.filter import SafetyFilter
from agents.params import FilterParams
from agents.qp import CbfQp, best_along, solve_exact
from schemas.actuator import ACTUATOR_MODELS, ActuatorConfig
from tools.launch.local import build_controllers, run_local
from tools.suite.families import generate

B = 0.2 - 1e-7
speed = st.floats(-0.3, 0.3)
angle = st.floats(-math.pi, math.pi)


def _rows_hold(u, rows, tol=1e-9):
    return all(a * u[0] + c * u[1] - b >= -tol * max(1.0, math.hypot(a, c)) for a, c, b in rows)


def _filter(**limits) -> SafetyFilter:
    return SafetyFilter(FilterParams(**limits), rays=360, max_range=0.5)


def test_without_limits_the_filter_adds_no_rows():
    f = _filter()
    assert not f.params.limited
    ranges = np.full(360, 0.3)
    f.step(ranges, (0.0, 0.0, 0.0), (1.0, 0.0))
    assert f._limits is None


@settings(max_examples=200, deadline=None)
@given(v0=st.floats(-0.2, 0.2), w0=st.floats(-2.84, 2.84), theta=angle)
def test_the_rows_contain_the_previous_command_turned_with_the_robot(v0, w0, theta):
    f = _filter(omega_max=2.84, alpha_max=3.2, accel_max=2.5)
    f._prev_cmd, f._dt = (v0, w0), 0.02
    c, s = math.cos(theta), math.sin(theta)
    rows = f.reachable_rows(c, s)
    ell = f.params.lookahead
    u = (v0 * c - ell * w0 * s, v0 * s + ell * w0 * c)
    if abs(u[0]) <= B and abs(u[1]) <= B:
        assert len(rows) == 4
        assert _rows_hold(u, rows)


@settings(max_examples=200, deadline=None)
@given(v0=st.floats(-0.2, 0.2), w0=st.floats(-2.84, 2.84), theta=angle, ux=speed, uy=speed)
def test_every_answer_of_the_limited_qp_is_a_command_the_robot_can_drive(v0, w0, theta, ux, uy):
    f = _filter(omega_max=2.84, alpha_max=3.2, accel_max=2.5)
    f._prev_cmd, f._dt = (v0, w0), 0.02
    rows = f.reachable_rows(math.cos(theta), math.sin(theta))
    u = solve_exact((ux, uy), rows, box=B)
    assert u is not None  # the rows always leave a command inside the input box
    v, w = (u[0] * math.cos(theta) + u[1] * math.sin(theta),
            (-u[0] * math.sin(theta) + u[1] * math.cos(theta)) / f.params.lookahead)  # fmt: skip
    assert abs(w) <= 2.84 + 1e-6
    if len(rows) == 4:  # the rate bands were kept
        assert abs(w - w0) <= 3.2 * 0.02 + 1e-6
        assert abs(v - v0) <= 2.5 * 0.02 + 1e-9


@settings(max_examples=200, deadline=None)
@given(unom=st.tuples(speed, speed), g=st.tuples(st.floats(-8, 8), st.floats(-8, 8)),
       rhs=st.floats(-1.0, 0.3), theta=angle)  # fmt: skip
def test_limits_that_do_not_bind_leave_the_answer_unchanged(unom, g, rhs, theta):
    qp = CbfQp(bound=B, backend="exact")
    free = qp.solve(unom, g, rhs)
    n = (-math.sin(theta), math.cos(theta))
    band = [(n[0], n[1], -1.0), (-n[0], -n[1], -1.0)]  # |n . u| <= 1 m/s: never binds
    limited = qp.solve(unom, g, rhs, limits=band)
    assert free.feasible == limited.feasible
    if free.feasible:
        assert math.isclose(free.ux, limited.ux, abs_tol=1e-9)
        assert math.isclose(free.uy, limited.uy, abs_tol=1e-9)


def test_the_fastest_way_up_within_the_limits_is_a_vertex_of_them():
    # u_x <= 0.05 and the box: furthest along (1, 1) is (0.05, box)
    assert best_along((1.0, 1.0), [(-1.0, 0.0, -0.05)], box=0.1) == (0.05, 0.1)
    assert best_along((1.0, 0.0), [(1.0, 0.0, 0.2)], box=0.1) is None  # u_x >= 0.2: empty


def test_a_robot_is_told_its_own_limits_and_response_time_unless_its_table_sets_them():
    burger = ActuatorConfig(**ACTUATOR_MODELS["turtlebot3-burger"])
    told = registry.with_platform("ce-cbf", {}, burger)
    assert told == {"v_max": 0.22, "omega_max": 2.84, "predict": burger.response_time}
    assert burger.response_time == pytest.approx(0.04 + 0.22 / 2.5)  # latency + ramp to v_max
    told = registry.with_platform("ce-cbf", {"omega_max": 0.0, "predict": 0.0}, burger)
    assert told == {"omega_max": 0.0, "predict": 0.0, "v_max": 0.22}
    assert registry.with_platform("ce-cbf", {}, ActuatorConfig()) == {}


def test_under_the_burger_limits_no_command_is_faster_than_the_burger_can_drive():
    sc = generate("swap-4", 0).with_overrides(actuator={"model": "turtlebot3-burger"})
    commands = []
    summary = run_local(sc, on_step=lambda tick, name, obs, cmd: commands.append(cmd))
    assert summary["success"]
    assert len(commands) > 1000
    assert max(abs(c.omega) for c in commands) <= 2.84 + 1e-6
    assert max(abs(c.v) for c in commands) <= 0.22 + 1e-9


def test_the_paper_trap_is_left_when_the_circulation_row_asks_more_turn_than_the_robot_has():
    # The static preset's k_abs = 0.2 m/s sideways needs omega = 3.3 rad/s facing the
    # wall; the Burger turns at 2.84. Circulating as fast as it can still leaves the trap.
    sc = generate("nonconvex-paper", 0).with_overrides(actuator={"model": "turtlebot3-burger"})
    built = build_controllers(sc)
    assert all(c.params.omega_max == 2.84 for _, c in built.values())
    assert run_local(sc)["success"]
