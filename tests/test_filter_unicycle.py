"""The SI <-> unicycle map and the nominal controller."""

import math

from hypothesis import given, settings
from hypothesis import strategies as st

from agents.nominal import nominal_input
from agents.unicycle import lookahead_point, si_to_unicycle, unicycle_to_si

speeds = st.floats(-1.0, 1.0)
angles = st.floats(-10.0, 10.0)
lengths = st.floats(0.01, 1.0)


@settings(deadline=None)  # no timing assertions: a loaded machine is slow
@given(speeds, speeds, angles, lengths)
def test_si_to_unicycle_round_trips(ux, uy, theta, ell):
    v, omega = si_to_unicycle(ux, uy, theta, ell)
    bx, by = unicycle_to_si(v, omega, theta, ell)
    assert math.isclose(bx, ux, abs_tol=1e-12)
    assert math.isclose(by, uy, abs_tol=1e-12)


@settings(deadline=None)  # no timing assertions: a loaded machine is slow
@given(speeds, speeds, angles, lengths)
def test_unicycle_to_si_round_trips(v, omega, theta, ell):
    ux, uy = unicycle_to_si(v, omega, theta, ell)
    bv, bomega = si_to_unicycle(ux, uy, theta, ell)
    assert math.isclose(bv, v, abs_tol=1e-12)
    assert math.isclose(bomega, omega, abs_tol=1e-10)


def test_forward_input_drives_straight():
    v, omega = si_to_unicycle(0.1, 0.0, 0.0, 0.06)
    assert (v, omega) == (0.1, 0.0)


def test_unicycle_moves_the_lookahead_point_with_u():
    """Numerical derivative of the look-ahead point under (v, omega) equals u."""
    x, y, th, ell, dt = 0.3, -0.2, 0.7, 0.06, 1e-7
    ux, uy = 0.05, -0.12
    v, omega = si_to_unicycle(ux, uy, th, ell)
    p0 = lookahead_point(x, y, th, ell)
    p1 = lookahead_point(x + v * math.cos(th) * dt, y + v * math.sin(th) * dt, th + omega * dt, ell)
    assert math.isclose((p1[0] - p0[0]) / dt, ux, abs_tol=1e-6)
    assert math.isclose((p1[1] - p0[1]) / dt, uy, abs_tol=1e-6)


def test_nominal_is_proportional_below_the_limit():
    assert nominal_input(0.0, 0.0, 0.1, -0.05, p_gain=1.0, speed_limit=0.3) == (0.1, -0.05)


@settings(deadline=None)  # no timing assertions: a loaded machine is slow
@given(st.floats(-5, 5), st.floats(-5, 5))
def test_nominal_never_exceeds_the_speed_limit(gx, gy):
    ux, uy = nominal_input(0.0, 0.0, gx, gy, p_gain=1.0, speed_limit=0.2828)
    assert math.hypot(ux, uy) <= 0.2828


def test_nominal_over_the_limit_is_scaled_just_below_it():
    ux, uy = nominal_input(0.0, 0.0, 3.0, 4.0, p_gain=1.0, speed_limit=0.5)
    assert math.isclose(math.hypot(ux, uy), 0.5 - 1e-7, rel_tol=1e-12)
    assert math.isclose(ux / uy, 0.75)
