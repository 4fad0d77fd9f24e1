"""Scan outlier rejection (agents.scan_filter) and where the filter applies it."""

import numpy as np
import pytest
from hypothesis import given
from hypothesis import strategies as st

from agents.filter import SafetyFilter
from agents.params import FilterParams, ParamError
from agents.scan_filter import median_filter_scan

D_MAX = 0.5
BODY = 0.1


def filtered(ranges, window=5):
    return median_filter_scan(
        np.asarray(ranges, dtype=np.float32), max_range=D_MAX, body_radius=BODY, window=window
    )


def wall_scan():
    """A wall 0.3 m away over rays 80..100, nothing elsewhere."""
    r = np.full(360, D_MAX, dtype=np.float32)
    r[80:101] = 0.3
    return r


def test_an_isolated_phantom_return_is_removed():
    r = np.full(360, D_MAX, dtype=np.float32)
    r[200] = 0.22
    assert np.all(filtered(r) == D_MAX)


def test_a_return_inside_the_robot_body_is_no_return_even_without_median():
    r = np.full(360, D_MAX, dtype=np.float32)
    r[10:13] = 0.05
    assert np.all(filtered(r, window=1) == D_MAX)


def test_a_wall_keeps_its_extent_and_ranges():
    out = filtered(wall_scan())
    assert np.array_equal(out, wall_scan().astype(np.float64))


def test_a_dropout_in_a_wall_is_filled():
    r = wall_scan()
    r[90] = np.nan
    assert out_equals_wall(filtered(r))


def out_equals_wall(out):
    return np.array_equal(out, wall_scan().astype(np.float64))


def test_the_median_wraps_around_ray_zero():
    r = np.full(360, D_MAX, dtype=np.float32)
    r[[358, 359, 0, 1, 2]] = 0.3
    r[0] = D_MAX  # a dropout at ray 0 with wall rays on both sides of the wrap
    assert filtered(r)[0] == pytest.approx(0.3)


def test_negative_rays_stay_negative_for_the_reader_to_count():
    r = wall_scan()
    r[5] = -1.0
    out = filtered(r)
    assert out[5] == -1.0
    assert np.array_equal(np.delete(out, 5), np.delete(wall_scan().astype(np.float64), 5))


def test_the_input_is_not_modified():
    r = wall_scan()
    r[200] = 0.05
    before = r.copy()
    filtered(r)
    assert np.array_equal(r, before)


def test_something_that_is_not_a_scan_is_passed_through_for_the_reader_to_refuse():
    bad = np.zeros((2, 3))
    assert median_filter_scan(bad, max_range=D_MAX, body_radius=BODY) is not None
    assert median_filter_scan("x", max_range=D_MAX, body_radius=BODY) == "x"


def test_an_even_window_is_refused():
    with pytest.raises(ValueError, match="odd number of rays"):
        filtered(wall_scan(), window=4)


@given(
    st.lists(st.floats(-0.125, 0.75, width=32) | st.just(float("nan")), min_size=9, max_size=40),
    st.sampled_from([3, 5, 7]),
)
def test_the_result_is_the_circular_median_of_the_cleaned_rays(values, window):
    r = np.array(values, dtype=np.float32)
    clean = np.where((r >= BODY) & (r < D_MAX), r, D_MAX).astype(np.float64)
    half = window // 2
    idx = (np.arange(len(r))[:, None] + np.arange(-half, half + 1)) % len(r)
    expected = np.median(clean[idx], axis=1)
    expected[r < 0] = r[r < 0]
    assert np.array_equal(filtered(r, window), expected)


# ---- parameters and variants ---------------------------------------------------------


def test_only_the_default_variant_filters_scans_by_default():
    windows = {v: FilterParams(variant=v).scan_window for v in ("ce-cbf", "ce-cbf-paper")}
    assert windows == {"ce-cbf": 5, "ce-cbf-paper": 1}


def test_any_variant_can_ask_for_the_scan_filter():
    assert FilterParams(variant="cbf-qp", scan_median=3).scan_window == 3


def test_the_default_variant_can_turn_it_off():
    assert FilterParams(scan_median=1).scan_window == 1


@pytest.mark.parametrize("value", [2, -1, 1.0, True, "5"])
def test_a_bad_scan_median_is_refused_with_what_is_allowed(value):
    with pytest.raises(ParamError, match="scan_median must be 0"):
        FilterParams(scan_median=value)


def test_a_phantom_inside_the_body_leaves_the_default_filter_unconstrained():
    r = np.full(360, D_MAX, dtype=np.float32)
    r[0] = 0.03
    rec = SafetyFilter(FilterParams()).step(r, (0.0, 0.0, 0.0), (1.0, 0.0))[1]
    assert (rec.status, rec.n_detected) == ("no_obstacle", 0)


def test_the_paper_variant_still_sees_the_raw_phantom():
    r = np.full(360, D_MAX, dtype=np.float32)
    r[0] = 0.03
    rec = SafetyFilter(FilterParams(variant="ce-cbf-paper")).step(r, (0.0, 0.0, 0.0), (1.0, 0.0))[1]
    assert rec.n_detected == 1
