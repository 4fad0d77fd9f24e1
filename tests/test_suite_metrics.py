"""The suite's metrics, aggregated from fake summaries (the outcome itself: test_outcome.py)."""

from __future__ import annotations

import pytest

from tools.suite.suite import aggregate, robot_outcome, run_metrics


def _robot(name="tb0", *, reached=False, t_reach=None, clearance=0.2, contacts=0, **extra):
    return {
        "name": name,
        "reached": reached,
        "t_reach": t_reach,
        "min_clearance": clearance,
        "contacts": contacts,
        **extra,
    }


def test_a_robots_outcome_is_the_one_its_summary_gives():
    robot = _robot(slowdown=0.9, deadlock=True, deadlock_at=3.0, failure="deadlock")
    out = robot_outcome(robot)
    assert (out["slowdown"], out["deadlock_at"], out["failure"]) == (0.9, 3.0, "deadlock")
    assert out["deadlock"] and not out["livelock"] and out["controller_faults"] == 0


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
        "controller_faults": 0,
        "sim_s": 12.0,
        "makespan": None,
        "smoothness": None,
    }


def test_a_run_without_summary_counts_as_failed():
    assert run_metrics(None, []) == {"ran": False, "success": False}


def _result(variant, family, metrics, wall=10.0):
    return {"variant": variant, "family": family, "metrics": metrics, "wall_s": wall}


def _metrics(success, *, contacts=0, clearance=0.1, t_goal=(), slow=(), dead=0, live=0):
    done = bool(t_goal) and not dead and not live
    return {
        "makespan": max(t_goal) if done else None,
        "ran": True,
        "success": success,
        "contacts": contacts,
        "min_clearance": clearance,
        "t_goal": list(t_goal),
        "slowdown": list(slow),
        "deadlocks": dead,
        "livelocks": live,
        "controller_faults": 0,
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
        "median_makespan": 10.0,
        "deadlocks": 0,
        "livelocks": 1,
        "controller_faults": 0,
        "smoothness": ce["smoothness"],
        "wall_s": 30.0,
    }
    assert ce["smoothness"]["dv_per_s"] is None  # these fake runs have no smoothness
    assert (qp["success_pct"], qp["mean_t_goal"], qp["slowdown"], qp["deadlocks"]) == (
        0.0,
        None,
        None,
        2,
    )
