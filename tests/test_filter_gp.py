"""GP safety function: thinning, h, grad h, and the fused fast path."""

import numpy as np
import pytest
from hypothesis import assume, given, settings
from hypothesis import strategies as st
from hypothesis.extra.numpy import arrays

from agents import gp

ELL = 0.18


def naive_thinning(points, d_min):
    kept = []
    for i, p in enumerate(points):
        if all(np.linalg.norm(p - points[j]) > d_min for j in kept):
            kept.append(i)
    return kept


point_sets = arrays(
    np.float64, st.tuples(st.integers(0, 60), st.just(2)), elements=st.floats(-0.5, 0.5)
)


def no_ties(points, d_min):
    """No pair at d_min to within rounding (the Gram identity decides such ties either way)."""
    d = np.linalg.norm(points[:, None] - points[None, :], axis=-1)
    return not np.any(np.abs(d - d_min) < 1e-12)


@settings(deadline=None)  # no timing assertions: a loaded machine is slow
@given(point_sets)
def test_thinning_equals_the_greedy_scan_in_order(points):
    assume(no_ties(points, 0.05))
    d2 = gp.pairwise_sq_distances(points) if len(points) else np.zeros((0, 0))
    assert gp.thin_indices(d2, 0.05) == naive_thinning(points, 0.05)


def test_thinning_keeps_the_first_of_close_points():
    pts = np.array([[0.0, 0.0], [0.04, 0.0], [0.08, 0.0], [0.12, 0.0]])
    np.testing.assert_array_equal(gp.thin_points(pts, 0.05), pts[[0, 2]])


def test_thinning_drops_a_point_exactly_at_d_min():
    pts = np.array([[0.0, 0.0], [0.0, 0.5]])
    assert gp.thin_indices(gp.pairwise_sq_distances(pts), 0.5) == [0]


def test_thinning_keeps_a_point_just_beyond_d_min():
    pts = np.array([[0.0, 0.0], [0.0, 0.05 + 1e-9]])
    assert gp.thin_indices(gp.pairwise_sq_distances(pts), 0.05) == [0, 1]


def test_h_is_one_without_points():
    model = gp.fit(np.zeros((0, 2)), length_scale=ELL)
    assert model.h(np.array([[0.3, 0.1]])).tolist() == [1.0]
    assert model.value_and_grad(0.3, 0.1) == (1.0, 0.0, 0.0)


def test_h_is_low_at_an_obstacle_point_and_high_far_away():
    model = gp.fit(np.array([[0.0, 0.0]]), length_scale=ELL)
    near, far = model.h(np.array([[0.0, 0.0], [5.0, 5.0]]))
    assert near < 0.0
    assert far == pytest.approx(0.9)


def test_gradient_points_away_from_the_obstacle():
    model = gp.fit(np.array([[0.0, 0.0]]), length_scale=ELL)
    _, gx, gy = model.value_and_grad(0.1, 0.0)
    assert gx > 0.0 and abs(gy) < 1e-12


@settings(max_examples=60, deadline=None)
@given(
    arrays(np.float64, st.tuples(st.integers(1, 20), st.just(2)), elements=st.floats(-0.4, 0.4)),
    st.floats(-0.3, 0.3),
    st.floats(-0.3, 0.3),
)
def test_gradient_agrees_with_finite_differences(raw, x, y):
    model = gp.fit(gp.thin_points(raw, 0.05), length_scale=ELL)
    h, gx, gy = model.value_and_grad(x, y)
    e = 1e-6
    hx = model.h(np.array([[x + e, y], [x - e, y], [x, y + e], [x, y - e]]))
    assert h == pytest.approx(model.h(np.array([[x, y]]))[0], abs=1e-12)
    assert gx == pytest.approx((hx[0] - hx[1]) / (2 * e), abs=1e-5)
    assert gy == pytest.approx((hx[2] - hx[3]) / (2 * e), abs=1e-5)


def test_evaluate_matches_the_fitted_object():
    pts = np.array([[0.1, 0.2], [0.3, -0.1]])
    model = gp.fit(pts, length_scale=ELL)
    q = np.array([[0.0, 0.0], [0.2, 0.1]])
    np.testing.assert_allclose(
        gp.evaluate(model.points, model.beta, q, length_scale=ELL), model.h(q), rtol=0, atol=0
    )


@settings(max_examples=60, deadline=None)
@given(
    arrays(np.float64, st.tuples(st.integers(1, 80), st.just(2)), elements=st.floats(-0.5, 0.5)),
    st.floats(-0.1, 0.1),
    st.floats(-0.1, 0.1),
    st.sampled_from([1.0, 0.5, 1.5]),
)
def test_fused_path_equals_the_reference_functions(points, qx, qy, sigma_f):
    assume(no_ties(points, 0.05))
    fused = gp.LidarSafety(360, min_distance=0.05, length_scale=ELL, sigma_f=sigma_f)
    res = fused(points, (points**2).sum(axis=1), qx, qy)
    kept = gp.thin_indices(gp.pairwise_sq_distances(points), 0.05)
    model = gp.fit(points[kept], length_scale=ELL, sigma_f=sigma_f)
    h, gx, gy = model.value_and_grad(qx, qy)
    assert fused.value_at(res.points, res.beta, qx, qy) == pytest.approx(h, abs=1e-9)
    assert res.kept.tolist() == kept
    assert res.h == pytest.approx(h, abs=1e-9)
    assert res.grad[0] == pytest.approx(gx, abs=1e-8)
    assert res.grad[1] == pytest.approx(gy, abs=1e-8)


def test_fused_path_is_unaffected_by_earlier_calls():
    fused = gp.LidarSafety(360, min_distance=0.05, length_scale=ELL)
    a = np.array([[0.2, 0.0], [0.2, 0.1]])
    first = fused(a, (a**2).sum(axis=1), 0.0, 0.0)
    b = np.random.default_rng(1).uniform(-0.5, 0.5, (200, 2))
    fused(b, (b**2).sum(axis=1), 0.1, 0.1)
    again = fused(a, (a**2).sum(axis=1), 0.0, 0.0)
    assert (again.h, again.grad) == (first.h, first.grad)


def test_fused_path_keeps_every_distinct_point_with_d_min_zero():
    fused = gp.LidarSafety(360, min_distance=0.0, length_scale=ELL)
    p = np.random.default_rng(2).uniform(-0.5, 0.5, (70, 2))
    assert fused(p, (p**2).sum(axis=1), 0.0, 0.0).kept.tolist() == list(range(70))


def test_fused_path_ends_even_with_squared_norms_that_do_not_match_the_points():
    # every point still drops itself, so thinning cannot loop forever on bad input
    fused = gp.LidarSafety(360, min_distance=0.05, length_scale=ELL)
    p = np.array([[0.2, 0.0], [0.3, 0.0], [0.4, 0.0]])
    res = fused(p, np.full(3, 100.0), 0.0, 0.0)
    assert 1 <= len(res.kept) <= 3


def test_ray_returns_give_the_same_gp_as_the_points_they_stand_for():
    rng = np.random.default_rng(3)
    angles = np.sort(rng.choice(360, 90, replace=False)) * (np.pi / 180.0)
    ranges = rng.uniform(0.1, 0.5, 90)
    directions = np.exp(1j * angles)
    points = np.stack([ranges * np.cos(angles), ranges * np.sin(angles)], axis=1)
    fused = gp.LidarSafety(360, min_distance=0.05, length_scale=ELL)
    a = fused.from_rays(directions, ranges, 0.05, -0.02)
    b = fused(points, ranges**2, 0.05, -0.02)
    assert a.kept.tolist() == b.kept.tolist()
    assert a.h == pytest.approx(b.h, abs=1e-12)
    assert a.grad == pytest.approx(b.grad, abs=1e-10)
    assert a.beta == pytest.approx(b.beta, abs=1e-9)
