"""The suite's metrics, computed from fake summaries and series."""

from __future__ import annotations

import pytest

from tools.suite import (
    DEADLOCK_AFTER,
    RobotSeries,
    aggregate,
    first_stall,
    moved_at_end,
    robot_outcome,
    run_metrics,
    slowdown,
)

DT = 0.02


def _ticks(n: int) -> list[float]:
    return [round(k * DT, 9) for k in range(n)]


def _series(xs: list[float], *, circulating: bool = False) -> RobotSeries:
    t = _ticks(len(xs))
    return RobotSeries(
        filter_t=t,
        u=[0.1] * len(xs),
        u_nom=[0.2] * len(xs),
        circulating=[circulating] * len(xs),
        pose_t=t,
        x=xs,
        y=[0.0] * len(xs),
    )


def _robot(name="tb0", *, reached=False, t_reach=None, clearance=0.2, contacts=0, **extra):
    return {
        "name": name,
        "reached": reached,
        "t_reach": t_reach,
        "min_clearance": clearance,
        "contacts": contacts,
        **extra,
    }


def _moving_then_still(moving_s: float, still_s: float, speed: float = 0.1) -> list[float]:
    n_move, n_still = round(moving_s / DT), round(still_s / DT)
    xs = [k * speed * DT for k in range(n_move + 1)]
    return xs + [xs[-1]] * n_still


def test_slowdown_is_the_ratio_of_summed_speeds_before_the_goal():
    t = [0.0, 1.0, 2.0, 3.0]
    assert slowdown(t, [0.1, 0.2, 0.0, 5.0], [0.2, 0.2, 0.2, 0.0], t_reach=2.5) == 0.5
    assert slowdown(t, [0.1, 0.2, 0.0, 5.0], [0.2, 0.2, 0.2, 0.0], t_reach=None) == pytest.approx(
        5.3 / 0.6
    )


def test_slowdown_is_none_without_a_nominal_input():
    assert slowdown([0.0, 1.0], [0.0, 0.0], [0.0, 0.0], t_reach=None) is None
    assert slowdown([], [], [], t_reach=None) is None


def test_a_stall_is_first_flagged_5_s_after_the_robot_stopped():
    xs = _moving_then_still(10.0, 8.0)
    assert first_stall(_ticks(len(xs)), xs, [0.0] * len(xs)) == pytest.approx(10.0 + 4.5, abs=0.03)


def test_dithering_in_place_is_a_stall():
    xs = [0.02 * (k % 2) for k in range(400)]  # 1 m/s back and forth, nowhere
    assert first_stall(_ticks(400), xs, [0.0] * 400) == pytest.approx(DEADLOCK_AFTER)


def test_driving_at_2_cm_per_s_is_no_stall():
    xs = [k * 0.02 * DT for k in range(600)]
    assert first_stall(_ticks(600), xs, [0.0] * 600) is None


def test_motion_at_the_end_is_the_net_displacement_over_the_last_5_s():
    xs = _moving_then_still(10.0, 2.0)
    assert moved_at_end(_ticks(len(xs)), xs, [0.0] * len(xs)) == pytest.approx(0.3, abs=1e-9)
    assert moved_at_end(_ticks(10), [0.0] * 10, [0.0] * 10) is None


def test_a_robot_standing_still_at_the_end_away_from_its_goal_is_deadlocked():
    out = robot_outcome(_robot(), _series(_moving_then_still(2.0, DEADLOCK_AFTER + 0.1)))
    assert (out["failure"], out["deadlock"], out["livelock"]) == ("deadlock", True, False)
    assert out["deadlock_at"] == pytest.approx(2.0 + 4.5, abs=0.03)


def test_a_robot_that_stopped_briefly_and_drives_on_is_late():
    out = robot_outcome(_robot(), _series(_moving_then_still(2.0, DEADLOCK_AFTER - 1.0) + [1.0]))
    assert out["failure"] == "late" and out["deadlock_at"] is None


def test_a_robot_moving_and_circulating_at_the_end_is_livelocked():
    out = robot_outcome(_robot(), _series(_moving_then_still(10.0, 0.0), circulating=True))
    assert (out["failure"], out["deadlock"], out["livelock"]) == ("livelock", False, True)


def test_a_robot_standing_still_while_circulating_is_deadlocked_not_livelocked():
    out = robot_outcome(_robot(), _series(_moving_then_still(1.0, 9.0), circulating=True))
    assert out["failure"] == "deadlock"


def test_cbf_qp_never_circulates():
    series = _series(_moving_then_still(10.0, 0.0), circulating=True)
    out = robot_outcome(_robot(variant="cbf-qp"), series)
    assert out["circulating_at_end"] is False and out["failure"] == "late"


def test_a_robot_at_its_goal_has_no_failure():
    series = _series(_moving_then_still(2.0, 10.0), circulating=True)
    out = robot_outcome(_robot(reached=True, t_reach=2.0), series)
    assert (out["failure"], out["deadlock"], out["livelock"]) == (None, False, False)
    assert out["slowdown"] == pytest.approx(0.5)


def test_world_fields_win_over_the_observed_series():
    robot = _robot(slowdown=0.9, deadlock=True, deadlock_at=3.0, livelock=False)
    out = robot_outcome(robot, _series(_moving_then_still(10.0, 0.0)))
    assert (out["slowdown"], out["deadlock_at"], out["failure"]) == (0.9, 3.0, "deadlock")


def test_world_flags_alone_call_a_robot_that_once_stood_still_deadlocked():
    out = robot_outcome(_robot(deadlock=True, deadlock_at=3.0, livelock=True), None)
    assert out["failure"] == "deadlock"


def test_a_robot_the_world_saw_stall_but_that_circulates_at_the_end_is_livelocked():
    robot = _robot(deadlock=True, deadlock_at=3.0, livelock=True)
    out = robot_outcome(robot, _series(_moving_then_still(10.0, 0.0), circulating=True))
    assert out["failure"] == "livelock"


def test_without_series_or_world_fields_the_failure_kind_is_unknown():
    out = robot_outcome(_robot(), None)
    assert out["failure"] is None and out["slowdown"] is None
    assert (
        run_metrics({"success": False, "contacts": 0, "robots": [_robot()]}, [out])["unknown"] == 1
    )


def _summary(*robots, contacts=0, success=None):
    ok = all(r["reached"] for r in robots) and contacts == 0
    return {
        "success": ok if success is None else success,
        "contacts": contacts,
        "sim_s": 12.0,
        "robots": list(robots),
    }


def test_run_metrics_from_a_summary():
    robots = [_robot("tb0", reached=True, t_reach=8.0, clearance=0.12), _robot("tb1")]
    outcomes = [
        {"reached": True, "slowdown": 0.8, "deadlock": False, "livelock": False},
        {
            "reached": False,
            "slowdown": 0.4,
            "deadlock": True,
            "livelock": False,
            "failure": "deadlock",
        },
    ]
    m = run_metrics(_summary(*robots, contacts=2), outcomes)
    assert m == {
        "ran": True,
        "success": False,
        "contacts": 2,
        "min_clearance": 0.12,
        "t_goal": [8.0],
        "slowdown": [0.8, 0.4],
        "deadlocks": 1,
        "livelocks": 0,
        "unknown": 0,
        "sim_s": 12.0,
    }


def test_a_run_without_summary_counts_as_failed():
    assert run_metrics(None, []) == {"ran": False, "success": False}


def _result(variant, family, metrics, wall=10.0):
    return {"variant": variant, "family": family, "metrics": metrics, "wall_s": wall}


def _metrics(success, *, contacts=0, clearance=0.1, t_goal=(), slow=(), dead=0, live=0):
    return {
        "ran": True,
        "success": success,
        "contacts": contacts,
        "min_clearance": clearance,
        "t_goal": list(t_goal),
        "slowdown": list(slow),
        "deadlocks": dead,
        "livelocks": live,
        "unknown": 0,
        "sim_s": 1.0,
    }


def test_aggregate_per_variant_and_family():
    results = [
        _result("ce-cbf", "swap-8", _metrics(True, clearance=0.2, t_goal=[8, 10], slow=[0.5])),
        _result(
            "ce-cbf",
            "swap-8",
            _metrics(False, contacts=3, clearance=-0.01, t_goal=[12], slow=[0.7], live=1),
        ),  # noqa: E501
        _result("ce-cbf", "swap-8", {"ran": False, "success": False}),
        _result("cbf-qp", "swap-8", _metrics(False, t_goal=[], dead=2)),
    ]
    ce, qp = aggregate(results)
    assert ce == {
        "variant": "ce-cbf",
        "family": "swap-8",
        "runs": 3,
        "errors": 1,
        "successes": 1,
        "success_pct": pytest.approx(100 / 3),
        "contacts": 3,
        "min_clearance": -0.01,
        "mean_t_goal": 10.0,
        "slowdown": pytest.approx(0.6),
        "deadlocks": 0,
        "livelocks": 1,
        "unknown": 0,
        "wall_s": 30.0,
    }
    assert (qp["success_pct"], qp["mean_t_goal"], qp["slowdown"], qp["deadlocks"]) == (
        0.0,
        None,
        None,
        2,
    )
