"""The QP: OSQP and the exact solver agree, answers satisfy every constraint, infeasibility."""

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from agents.qp import FEASIBILITY_TOL, CbfQp, solve_exact

B = 0.2 - 1e-7
speed = st.floats(-0.3, 0.3)
grad = st.floats(-8.0, 8.0)
angle = st.floats(-math.pi, math.pi)


def violation(u, g, rhs, cir, k_sts):
    ux, uy = u
    v = [rhs - (g[0] * ux + g[1] * uy), abs(ux) - B, abs(uy) - B]
    if cir is not None:
        v.append(k_sts - (cir[0] * ux + cir[1] * uy))
    return max(v)


problems = st.tuples(
    st.tuples(speed, speed),
    st.tuples(grad, grad),
    st.floats(-1.0, 0.5),
    st.one_of(st.none(), angle),
    st.floats(-0.3, 0.2),
)


@pytest.fixture(scope="module")
def qps():
    return CbfQp(bound=B, backend="osqp"), CbfQp(bound=B, backend="exact")


@settings(max_examples=300, deadline=None)
@given(problems)
def test_feasible_answers_satisfy_every_constraint(qps, problem):
    unom, g, rhs, phi, k_sts = problem
    cir = None if phi is None else (math.cos(phi), math.sin(phi))
    for qp in qps:
        res = qp.solve(unom, g, rhs, cir, k_sts)
        if res.feasible:
            assert violation((res.ux, res.uy), g, rhs, cir, k_sts) <= 1e-6
            assert abs(res.ux) <= B and abs(res.uy) <= B


def _circulation(g: tuple[float, float], with_cir: bool) -> tuple[float, float] | None:
    """As in the filter, u_cir is grad h turned by 90 degrees (None: no circulation row,
    also when grad h is too short to turn)."""
    norm = math.hypot(*g)
    return (-g[1] / norm, g[0] / norm) if with_cir and norm > 1e-3 else None


@settings(max_examples=300, deadline=None)
@given(problems, st.booleans())
def test_osqp_and_exact_backends_give_the_same_answer(qps, problem, with_cir):
    """As in the filter, u_cir is grad h turned by 90 degrees."""
    unom, g, rhs, _, k_sts = problem
    cir = _circulation(g, with_cir)
    a, b = (qp.solve(unom, g, rhs, cir, k_sts) for qp in qps)
    assert a.feasible == b.feasible
    if a.feasible:
        assert a.ux == pytest.approx(b.ux, abs=1e-6)
        assert a.uy == pytest.approx(b.uy, abs=1e-6)


@settings(max_examples=300, deadline=None)
@given(problems, st.booleans())
def test_answers_osqp_delivers_itself_are_exact_to_rounding(qps, problem, with_cir):
    """OSQP answers are polished and KKT-certified, so they match the exact solver closely."""
    unom, g, rhs, _, k_sts = problem
    cir = _circulation(g, with_cir)
    a, b = (qp.solve(unom, g, rhs, cir, k_sts) for qp in qps)
    if a.solver == "osqp":
        assert a.feasible and b.feasible
        assert abs(a.ux - b.ux) <= 1e-8 and abs(a.uy - b.uy) <= 1e-8


def test_a_tiny_gradient_does_not_let_an_inexact_osqp_answer_through(qps):
    # found by hypothesis: grad.u >= 0 with |grad| ~ 0.008; OSQP's u_y = 1.6e-8 violated
    # it by only 1.2e-10 before the certificate normalised its rows
    problem = ((0.0, 0.015625), (0.0, -0.0078125), 0.0, None, 0.0)
    a, b = (qp.solve(*problem) for qp in qps)
    assert (b.ux, b.uy) == (0.0, 0.0)
    assert abs(a.ux) <= 1e-12 and abs(a.uy) <= 1e-12


def test_osqp_solves_a_well_posed_problem_itself():
    # u_nom violates the CBF row (0.15 + 0.01 < 0.2): a solver is needed
    res = CbfQp(bound=B).solve((0.15, 0.05), (1.0, 0.2), 0.2, (-0.2, 1.0), -0.1)
    assert (res.feasible, res.solver, res.osqp_status) == (True, "osqp", "solved")


def test_a_problem_whose_clipped_nominal_input_meets_every_row_needs_no_solver():
    qp = CbfQp(bound=B)
    problem = ((0.35, 0.05), (1.0, 0.2), 0.05, (-0.2, 1.0), -0.1)  # u_x clipped to B
    res = qp.solve(*problem)
    assert (res.feasible, res.solver, res.ux, res.uy) == (True, "box", B, 0.05)
    osqp = CbfQp(bound=B)._solve_osqp(*problem)  # what OSQP answers: the same point
    assert (osqp.solver, osqp.ux, osqp.uy) == ("osqp", B, 0.05)


@settings(max_examples=300, deadline=None)
@given(problems, st.booleans())
def test_the_box_answer_is_the_exact_solvers(qps, problem, with_cir):
    unom, g, rhs, _, k_sts = problem
    cir = _circulation(g, with_cir)
    a = qps[0].solve(unom, g, rhs, cir, k_sts)
    if a.solver == "box":
        b = solve_exact(unom, [(*g, rhs)] + ([(*cir, k_sts)] if cir else []), box=B)
        assert b is not None and abs(a.ux - b[0]) <= 1e-12 and abs(a.uy - b[1]) <= 1e-12


@settings(max_examples=200, deadline=None)
@given(st.tuples(speed, speed), st.lists(st.tuples(grad, grad, st.floats(-1, 1)), max_size=4))
def test_exact_solver_is_optimal_against_a_grid(unom, rows):
    rows = rows + [(1.0, 0.0, -B), (-1.0, 0.0, -B), (0.0, 1.0, -B), (0.0, -1.0, -B)]
    x = solve_exact(unom, rows)
    g = np.linspace(-B, B, 81)
    ux, uy = np.meshgrid(g, g)
    ok = np.ones_like(ux, dtype=bool)
    for ax, ay, b in rows:
        ok &= ax * ux + ay * uy >= b
    if x is None:
        assert not ok.any()
        return
    cost = (x[0] - unom[0]) ** 2 + (x[1] - unom[1]) ** 2
    grid_cost = ((ux - unom[0]) ** 2 + (uy - unom[1]) ** 2)[ok]
    assert grid_cost.size == 0 or cost <= grid_cost.min() + 1e-12


def test_unconstrained_optimum_is_u_nom(qps):
    for qp in qps:
        res = qp.solve((0.1, -0.05), (1.0, 0.0), -1.0, None, 0.0)
        assert (res.feasible, res.ux, res.uy) == (True, pytest.approx(0.1), pytest.approx(-0.05))


def test_cbf_row_projects_u_nom(qps):
    # h = 0.5, c = 0.4: grad.u >= -0.1 with grad = (1, 0) forbids ux < -0.1
    for qp in qps:
        res = qp.solve((-0.15, 0.05), (1.0, 0.0), -0.1, None, 0.0)
        assert res.ux == pytest.approx(-0.1, abs=1e-9) and res.uy == pytest.approx(0.05, abs=1e-9)


def test_forced_circulation_beyond_the_box_is_infeasible(qps):
    for qp in qps:
        res = qp.solve((0.1, 0.0), (0.0, 1.0), -1.0, (-1.0, 0.0), 0.2)
        assert not res.feasible
        assert "circulation" in res.status


def test_circulation_row_feasible_by_less_than_the_tolerance_counts_as_infeasible(qps):
    tilt = 2.0 * FEASIBILITY_TOL / B  # |c_x| + |c_y| - 1 ~ tilt: slack ~ 2e-6 - 1e-7
    cir = (math.cos(tilt * 0.4), math.sin(tilt * 0.4))
    for qp in qps:
        assert not qp.solve((0.0, 0.0), (0.0, 1.0), -1.0, cir, 0.2).feasible


def test_cbf_row_that_no_bounded_input_meets_is_infeasible(qps):
    for qp in qps:
        res = qp.solve((0.0, 0.0), (1.0, 1.0), 0.5, None, 0.0)
        assert not res.feasible and "CBF" in res.status


def test_reset_forgets_the_warm_start():
    qp = CbfQp(bound=B)
    first = qp.solve((0.1, 0.1), (1.0, 0.5), 0.05, (0.3, 0.95), -0.1)
    qp.solve((-0.2, 0.2), (-1.0, 0.1), 0.01, None, 0.0)
    qp.reset()
    again = qp.solve((0.1, 0.1), (1.0, 0.5), 0.05, (0.3, 0.95), -0.1)
    assert (again.ux, again.uy, again.iterations) == (first.ux, first.uy, first.iterations)


def test_bad_bound_is_rejected():
    with pytest.raises(ValueError, match="bound must be a finite positive speed"):
        CbfQp(bound=0.0)


def test_a_sliver_feasible_set_goes_to_the_exact_solver_and_is_solved():
    qp = CbfQp(bound=0.2)
    # Circulation along an axis held at the input bound: the feasible set is u_x in
    # [0.2 - 1e-5, 0.2], far thinner than ADMM's tolerance.
    res = qp.solve((0.1, 0.1), (0.0, 1.0), -0.5, cir=(1.0, 0.0), k_sts=0.2 - 1e-5)
    assert res.feasible and res.solver == "exact"
    assert res.ux >= 0.2 - 1e-5 - 1e-12 and res.ux <= 0.2
    assert res.uy == pytest.approx(0.1)


def test_a_circulation_row_with_ample_slack_is_left_to_osqp():
    qp = CbfQp(bound=0.2)
    res = qp.solve((0.0, 0.1), (0.0, 1.0), -0.5, cir=(1.0, 0.0), k_sts=0.05)  # the row active
    assert res.feasible and res.solver == "osqp"
