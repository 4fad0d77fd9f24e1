"""schemas.validate: each check passes sensible values and names the field and value it refuses."""

from __future__ import annotations

import math

import numpy as np
import pytest

from schemas import validate
from schemas.codec import encode
from schemas.helpers import pose_msg, twist_msg
from schemas.peek import peek_frame_id, peek_pose_raw
from schemas.scenario import load_scenario

NAN, INF = float("nan"), float("inf")
BOX = validate.Bounds(-2.0, -1.0, 2.0, 1.0)
UNIT_Q = (0.0, 0.0, 0.0, 1.0)


def test_bounds_around_points_with_a_margin():
    b = validate.Bounds.around(np.array([[0.0, 0.0], [1.0, -2.0]]), 0.5)
    assert (b.xmin, b.ymin, b.xmax, b.ymax) == (-0.5, -2.5, 1.5, 0.5)
    assert b.contains(1.5, 0.5) and not b.contains(1.6, 0.0) and not b.contains(NAN, 0.0)
    with pytest.raises(ValueError, match="at least one point"):
        validate.Bounds.around(np.zeros((0, 2)), 1.0)


def test_a_scenarios_bounds_hold_its_starts_goals_and_obstacles_and_a_margin():
    sc = load_scenario("nonconvex")
    b = sc.bounds()
    for r in sc.robots:
        assert b.contains(*r.start[:2]) and b.contains(*r.goal)
    for ax, ay, bx, by in sc.segments():
        assert b.contains(ax, ay) and b.contains(bx, by)
    assert not b.contains(b.xmax + 0.01, 0.0)


@pytest.mark.parametrize("value", [NAN, INF, -INF])
def test_finite_names_the_field_and_value(value):
    assert validate.finite("a,b", 1.0, value) == f"b = {value!r} is not finite"
    assert validate.finite("v", value, 1.0) == f"v[0] = {value!r} is not finite"
    assert validate.finite("a,b", 1.0, -1e308) is None


def test_point_outside_the_bounds_or_absurd_is_refused():
    assert validate.point("goal", 1.0, 0.5, BOX) is None
    assert "outside the scene's bounds" in validate.point("goal", 3.0, 0.0, BOX)
    assert "-1e+308" in validate.point("goal", -1e308, 0.0)  # EVERYWHERE: |x| <= 1e6 m
    assert validate.point("goal", 1e5, 0.0) is None
    assert validate.point("goal", NAN, 0.0, BOX) == "goal.x = nan is not finite"


def test_quaternion_must_be_a_finite_rotation():
    assert validate.quaternion("q", 0.0, 0.0, math.sin(0.3), math.cos(0.3)) is None
    assert validate.quaternion("q", 0.0, 0.0, 0.0, 1.005) is None  # within 1 %
    assert "norm" in validate.quaternion("q", 0.0, 0.0, -1e308, 1.0)
    assert "norm 0" in validate.quaternion("q", 0.0, 0.0, 0.0, 0.0)
    assert validate.quaternion("q", 0.0, 0.0, NAN, 1.0) == "q.z = nan is not finite"


def test_frame():
    assert validate.frame("world", "world") is None
    assert validate.frame("map", "world") == "header.frame_id 'map' is not 'world'"


def test_stamp_window():
    assert validate.stamp(5.0, 5.0, ahead=0.0, behind=0.0) is None
    assert "ahead of the clock" in validate.stamp(5.1, 5.0, ahead=0.05, behind=1.0)
    assert "behind the clock" in validate.stamp(3.0, 5.0, ahead=0.05, behind=1.0)
    assert "not finite" in validate.stamp(INF, 5.0, ahead=1.0, behind=1.0)
    assert "2147483647" in validate.stamp(2**31 - 1, 5.0, ahead=1.0, behind=1.0)


def test_pose():
    assert validate.pose("world", 1.0, 0.0, 0.0, UNIT_Q) is None
    assert validate.pose("tb0", 1.0, 0.0, 0.0, UNIT_Q).startswith("header.frame_id")
    assert validate.pose("world", INF, 0.0, 0.0, UNIT_Q) == "pose.position.x = inf is not finite"
    assert validate.pose("world", 0.0, 0.0, NAN, UNIT_Q) == "pose.position.z = nan is not finite"
    assert "outside" in validate.pose("world", 5.0, 0.0, 0.0, UNIT_Q, BOX)
    assert "pose.orientation" in validate.pose("world", 0.0, 0.0, 0.0, (0.0, 0.0, 0.0, 3.0))


def test_goal():
    assert validate.goal("world", 1.0, 0.0, BOX) is None
    assert "outside" in validate.goal("world", -1e308, 0.0, BOX)
    assert "frame_id" in validate.goal("", 1.0, 0.0, BOX)


def test_scan():
    ok = np.full(360, 0.5, np.float32)
    ok[3] = np.nan  # no return
    ok[4] = np.inf  # no return
    assert validate.scan("tb0", "tb0", ok, 360, 0.02) is None
    assert validate.scan("tb0", "tb0", ok[:10], 360, 0.02) == "scan has 10 ranges, expected 360"
    assert "frame_id 'tb1'" in validate.scan("tb1", "tb0", ok, 360, 0.02)
    neg = ok.copy()
    neg[[7, 9]] = (-1.0, -np.inf)
    assert validate.scan("tb0", "tb0", neg, 360, 0.02) == (
        "scan.ranges[7] = -1 m is negative (2 are)"
    )
    for t in (NAN, -0.1, 1e30):
        assert "scan_time" in validate.scan("tb0", "tb0", ok, 360, t)


def test_command_limits():
    lim = {"v_max": 1.0, "omega_max": 10.0}
    assert validate.command("tb0", "tb0", -1.0, 10.0, **lim) is None
    assert "beyond the limit 1 m/s" in validate.command("tb0", "tb0", -1e308, 0.0, **lim)
    assert "angular.z" in validate.command("tb0", "tb0", 0.0, 11.0, **lim)
    assert "not finite" in validate.command("tb0", "tb0", NAN, 0.0, **lim)
    assert "frame_id" in validate.command("world", "tb0", 0.0, 0.0, **lim)


def test_filter_record():
    ok = validate.filter_record("tb0", "tb0", 0.1, (0.2, 0.0), (0.1, 0.1), speed_max=10.0)
    assert ok is None
    assert "u.y = inf" in validate.filter_record(
        "tb0", "tb0", 0.1, (0.2, 0.0), (0.1, INF), speed_max=10.0
    )


def test_a_filter_record_may_leave_out_what_its_controller_does_not_report():
    # NaN is "not reported" (a plug-in without u, cbf-qp without a circulation row)
    assert validate.filter_record("tb0", "tb0", NAN, (NAN, NAN), (NAN, NAN), speed_max=10.0) is None
    assert "|u_nom|" in validate.filter_record(
        "tb0", "tb0", 0.1, (1e308, 0.0), (0.1, 0.0), speed_max=10.0
    )


def test_a_filter_records_circulation_sense_is_plus_or_minus_one_or_zero():
    ok = dict(k_sts=0.1, u_nom=(0.2, 0.0), u=(0.1, 0.1), speed_max=10.0)
    for sense in (-1, 0, 1):
        assert validate.filter_record("tb0", "tb0", **ok, sense=sense) is None
    assert "sense = 5" in validate.filter_record("tb0", "tb0", **ok, sense=5)


def test_the_peeks_the_checks_read_match_the_message():
    data = encode(pose_msg(2.5, "world", 1.0, -2.0, 0.7))
    sec, nsec, (x, y, z, *q) = peek_pose_raw(data)
    assert (sec, nsec, x, y, z) == (2, 500_000_000, 1.0, -2.0, 0.0)
    assert validate.quaternion("q", *q) is None
    assert peek_frame_id(data) == "world"
    assert peek_frame_id(encode(twist_msg(0.0, "tb7", 0.0, 0.0))) == "tb7"
    assert peek_frame_id(encode(twist_msg(0.0, "", 0.0, 0.0))) == ""
