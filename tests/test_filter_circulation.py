"""Circulation coefficient, status bound, direction and the hold rule."""

import math

import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from agents.circulation import (
    HoldState,
    circulation_coefficient,
    circulation_direction,
    release_hold,
    start_hold,
    status_bound,
)
from agents.params import FilterParams

P = FilterParams()
vec = st.floats(-10.0, 10.0)


@settings(deadline=None)  # no timing assertions: a loaded machine is slow
@given(vec, vec, vec, vec, st.floats(-5.0, 5.0))
def test_k_cir_stays_in_minus_one_to_one(ux, uy, gx, gy, h):
    k = circulation_coefficient(ux, uy, gx, gy, h, a=P.a, h_c0=P.h_c0, b=P.b)
    assert -1.0 <= k <= 1.0


def test_k_cir_is_one_driving_head_on_close_to_an_obstacle():
    k = circulation_coefficient(0.2, 0.0, -1.0, 0.0, 0.3, a=P.a, h_c0=P.h_c0, b=P.b)
    assert k > 0.99


def test_k_cir_is_minus_one_driving_away_or_alongside():
    for ux, uy in [(0.2, 0.0), (0.0, 0.2)]:
        k = circulation_coefficient(ux, uy, 1.0, 0.0, 0.3, a=P.a, h_c0=P.h_c0, b=P.b)
        assert k < -0.99


def test_k_cir_matches_the_published_sigmoid_form():
    ux, uy, gx, gy, h = 0.1, 0.05, -0.8, 0.3, 0.85
    cos_psi = -(ux * gx + uy * gy) / (math.hypot(ux, uy) * math.hypot(gx, gy))
    z = P.a * (cos_psi / max(h, P.b) - 1.0 / P.h_c0)
    expected = 2.0 / (1.0 + math.exp(-z)) - 1.0
    got = circulation_coefficient(ux, uy, gx, gy, h, a=P.a, h_c0=P.h_c0, b=P.b)
    assert got == pytest.approx(expected, abs=1e-15)


def test_k_sts_maps_minus_one_to_minus_u_m_and_one_to_k_abs():
    assert status_bound(-1.0, k_abs=0.14, speed_limit=0.28) == pytest.approx(-0.28)
    assert status_bound(1.0, k_abs=0.14, speed_limit=0.28) == pytest.approx(0.14)


@settings(deadline=None)  # no timing assertions: a loaded machine is slow
@given(vec, vec)
def test_u_cir_is_grad_h_turned_a_quarter_left(gx, gy):
    cx, cy = circulation_direction(gx, gy)
    if gx == 0.0 and gy == 0.0:
        assert (cx, cy) == (0.0, 0.0)
    else:
        assert math.hypot(cx, cy) == pytest.approx(1.0)
        assert cx * gx + cy * gy == pytest.approx(0.0, abs=1e-9)
        assert gx * cy - gy * cx > 0.0  # counter-clockwise from grad h


def test_u_cir_of_a_subnormal_gradient_is_still_a_unit_vector():
    cx, cy = circulation_direction(5e-324, 5e-324)  # found by hypothesis
    assert math.hypot(cx, cy) == pytest.approx(1.0)
    assert (cx, cy) == pytest.approx((-math.sqrt(0.5), math.sqrt(0.5)))


def test_cos_psi_of_subnormal_vectors_stays_within_one():
    # u_nom straight into a subnormal grad h: cos psi = 1, not sqrt 2 from rounding
    got = circulation_coefficient(5e-324, 5e-324, -5e-324, -5e-324, 0.5, a=P.a, h_c0=P.h_c0, b=P.b)
    assert got == pytest.approx(math.tanh(0.5 * P.a * (1.0 / max(0.5, P.b) - 1.0 / P.h_c0)))


def test_hold_starts_above_the_threshold_and_remembers_d0():
    assert start_hold(HoldState(), 0.995, 1.7, hold_threshold=0.99) == HoldState(True, 1.7)
    assert start_hold(HoldState(), 0.98, 1.7, hold_threshold=0.99).hold is False


def test_hold_ends_only_once_closer_than_d0_minus_eps_d():
    held = HoldState(True, 1.7)
    assert release_hold(held, 1.41, hold_release=0.3).hold is True
    assert release_hold(held, 1.39, hold_release=0.3).hold is False
