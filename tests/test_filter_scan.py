"""Scan interpretation: what NaN, inf, negative and wrong-length ranges mean."""

import math

import numpy as np
import pytest

from agents.scan import RayTable, read_scan


def scan(**rays):
    r = np.full(8, 0.5, dtype=np.float32)
    for j, v in rays.items():
        r[int(j[1:])] = v
    return r


def test_ranges_below_max_range_are_returns():
    reading = read_scan(scan(j1=0.2, j5=0.49), rays=8, max_range=0.5)
    assert reading.ok and reading.rays.tolist() == [1, 5]
    assert reading.ranges.dtype == np.float64
    assert reading.ranges.tolist() == pytest.approx([0.2, 0.49])


@pytest.mark.parametrize("value", [0.5, 0.7, math.inf, math.nan])
def test_max_range_inf_and_nan_mean_no_return(value):
    reading = read_scan(scan(j3=value), rays=8, max_range=0.5)
    assert reading.ok and reading.rays.size == 0 and reading.reason == ""


def test_negative_ranges_are_ignored_and_counted():
    reading = read_scan(scan(j0=-0.1, j2=0.3, j4=-math.inf), rays=8, max_range=0.5)
    assert reading.ok and reading.rays.tolist() == [2]
    assert reading.n_invalid == 2 and reading.reason == "2 negative range(s) ignored"


def test_every_range_negative_is_a_bad_scan():
    reading = read_scan(np.full(8, -1.0), rays=8, max_range=0.5)
    assert not reading.ok and "every range is negative" in reading.reason


@pytest.mark.parametrize("ranges", [np.zeros(7), np.zeros((2, 8)), np.zeros(0)])
def test_wrong_shape_is_a_bad_scan_saying_what_was_expected(ranges):
    reading = read_scan(ranges, rays=8, max_range=0.5)
    assert not reading.ok and "expected 8 ranges" in reading.reason


def test_non_numbers_are_a_bad_scan():
    reading = read_scan(["a"] * 8, rays=8, max_range=0.5)
    assert not reading.ok and "not numbers" in reading.reason


def test_lists_are_accepted():
    assert read_scan([0.1] + [0.5] * 7, rays=8, max_range=0.5).rays.tolist() == [0]


def test_ray_j_points_at_scan_theta_plus_j_steps():
    table = RayTable(4)
    reading = read_scan([0.5, 0.2, 0.5, 0.5], rays=4, max_range=0.5)
    ((x, y),) = table.offsets(reading, scan_theta=math.pi / 2)
    assert x == pytest.approx(-0.2) and y == pytest.approx(0.0, abs=1e-15)
