"""agents.scan_filter.FilteredScanReader: the fused median filter and reader give
exactly what read_scan(median_filter_scan(...)) gives, on every kind of scan."""

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from agents.scan import read_scan
from agents.scan_filter import FilteredScanReader, median_filter_scan

D_MAX = 0.5
BODY = 0.1


def reference(ranges, rays, window=5):
    filtered = median_filter_scan(ranges, max_range=D_MAX, body_radius=BODY, window=window)
    return read_scan(filtered, rays=rays, max_range=D_MAX)


def assert_same(a, b):
    assert (a.ok, a.n_invalid, a.reason) == (b.ok, b.n_invalid, b.reason)
    assert a.rays.dtype == b.rays.dtype and np.array_equal(a.rays, b.rays)
    assert a.ranges.dtype == b.ranges.dtype and np.array_equal(a.ranges, b.ranges)


RANGE = st.floats(-0.125, 0.75, width=32) | st.just(float("nan")) | st.just(float("inf"))


@settings(max_examples=300, deadline=None)  # no timing: a busy machine must not fail it
@given(st.lists(RANGE, min_size=5, max_size=40), st.sampled_from([np.float32, np.float64]))
def test_any_scan_reads_as_the_filter_then_the_reader(values, dtype):
    r = np.array(values, dtype=dtype)
    reader = FilteredScanReader(len(r), max_range=D_MAX, body_radius=BODY)
    assert_same(reader(r), reference(r, len(r)))


@settings(max_examples=100, deadline=None)
@given(st.lists(st.floats(0.125, 0.75, width=32) | st.just(0.5), min_size=5, max_size=40))
def test_scans_without_in_body_or_invalid_rays_take_the_buffered_path_and_agree(values):
    r = np.array(values, dtype=np.float32)
    reader = FilteredScanReader(len(r), max_range=D_MAX, body_radius=BODY)
    first = reader(r)
    assert_same(first, reference(r, len(r)))
    reader(np.full(len(r), 0.2, dtype=np.float32))  # the buffers are reused ...
    assert_same(first, reference(r, len(r)))  # ... and an earlier reading is not changed


def test_a_wall_across_ray_zero_and_a_phantom():
    r = np.full(360, np.inf, dtype=np.float32)
    r[[357, 358, 359, 0, 1, 2]] = 0.3
    r[0] = np.nan  # a dropout in the wall, filled by the median
    r[200] = 0.22  # an isolated phantom, voted out
    reading = FilteredScanReader(360, max_range=D_MAX, body_radius=BODY)(r)
    assert reading.rays.tolist() == [0, 1, 357, 358, 359]  # ray 2 sees 2 returns of 5
    assert_same(reading, reference(r, 360))


@pytest.mark.parametrize("window", [1, 3, 7])
def test_other_windows_agree(window):
    r = np.random.default_rng(0).uniform(0.0, 0.7, 360).astype(np.float32)
    reader = FilteredScanReader(360, max_range=D_MAX, body_radius=BODY, window=window)
    assert_same(reader(r), reference(r, 360, window))


@pytest.mark.parametrize(
    "bad", [np.zeros((2, 3)), "x", [0.3] * 360, np.zeros(359), np.full(360, -1.0)]
)
def test_what_the_reader_refuses_it_refuses_with_read_scans_reason(bad):
    reading = FilteredScanReader(360, max_range=D_MAX, body_radius=BODY)(bad)
    assert_same(reading, reference(bad, 360))


def test_an_even_window_is_refused():
    with pytest.raises(ValueError, match="odd number of rays"):
        FilteredScanReader(360, max_range=D_MAX, body_radius=BODY, window=4)
