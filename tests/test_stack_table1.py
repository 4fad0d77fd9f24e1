"""The paper's Table 1 through the real distributed stack (router, world, one process per agent),
on each wire (the bridge layout and rmw_zenoh's, see schemas/wire.py).

Outcomes the published simulation gives (docs/algorithm.md section 9): the circulation-embedded
filter with hold reaches every goal; the plain CBF-QP stays stuck in front of the trap and
in the four-robot swap; circulation without hold loops in the trap and never reaches.
"""

from __future__ import annotations

import pytest

from tests.stack import run_summary

pytestmark = pytest.mark.stack


@pytest.fixture(params=["bridge", "ros2"])
def wire(request) -> list[str]:
    return ["--wire", request.param]


def test_nonconvex_trap_is_escaped_by_the_published_filter(tmp_path, wire):
    code, s = run_summary(tmp_path, "nonconvex", "--variant", "ce-cbf-paper", *wire)
    assert code == 0, s.get("violations")
    (robot,) = s["robots"]
    assert robot["reached"] and robot["contacts"] == 0
    assert 25.0 < robot["t_reach"] < 40.0  # published: 28.8-29.2 s (no input bounds when free)
    assert robot["min_clearance"] > 0.0
    assert robot["circulation_s"] > 5.0


def test_nonconvex_trap_holds_the_plain_cbf_qp(tmp_path, wire):
    code, s = run_summary(tmp_path, "nonconvex", "--variant", "cbf-qp", *wire)
    assert code == 1  # [expect] reach_all_within is violated
    (robot,) = s["robots"]
    assert not robot["reached"] and robot["contacts"] == 0
    assert robot["final_distance"] > 1.2  # published: stuck 1.5 m from the goal


def test_nonconvex_trap_loops_circulation_without_hold(tmp_path, wire):
    code, s = run_summary(tmp_path, "nonconvex", "--variant", "circulation", *wire)
    assert code == 1
    (robot,) = s["robots"]
    assert not robot["reached"] and robot["contacts"] == 0
    assert robot["final_distance"] > 1.2  # published: 1.6 m from the goal after 60 s
    assert robot["circulation_s"] > 1.0


def test_swap4_is_resolved_by_the_published_filter(tmp_path, wire):
    code, s = run_summary(tmp_path, "swap4", "--variant", "ce-cbf-paper", *wire)
    assert code == 0, s.get("violations")
    assert s["success"] and s["contacts"] == 0
    assert [r["reached"] for r in s["robots"]] == [True] * 4
    assert all(7.0 < r["t_reach"] < 12.0 for r in s["robots"])  # published: 8.3 s
    assert all(r["min_clearance"] > 0.0 for r in s["robots"])
    assert not any(r["deadlock"] or r["livelock"] for r in s["robots"])


def test_swap4_deadlocks_the_plain_cbf_qp(tmp_path, wire):
    code, s = run_summary(tmp_path, "swap4", "--variant", "cbf-qp", *wire)
    assert code == 1
    assert s["contacts"] == 0
    for r in s["robots"]:
        assert not r["reached"]
        assert r["final_distance"] > 0.8  # published: all four stuck 1.0 m from their goals
        assert r["deadlock"] and not r["livelock"]
