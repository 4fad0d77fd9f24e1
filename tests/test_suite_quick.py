"""The CI slice of the suite (``zencbf suite --quick``) through the real distributed stack.

A regression in the default filter fails the build here: every run of the slice (the
8-robot swap with three seeds, one random trap, the paper's trap) must reach every goal
with no contact, on each wire (the bridge layout and rmw_zenoh's).
"""

from __future__ import annotations

import json
import subprocess
import sys

import pytest

from tools.suite.suite import QUICK_PLAN

pytestmark = pytest.mark.stack


@pytest.fixture(scope="module", params=["bridge", "ros2"])
def quick(request, tmp_path_factory):
    out = tmp_path_factory.mktemp("quick") / "quick.json"
    proc = subprocess.run(
        [
            sys.executable,
            "-m",
            "tools.suite.suite",
            "--quick",
            "--json",
            str(out),
            "--wire",
            request.param,
        ],
        capture_output=True,
        text=True,
        timeout=600,
        stdin=subprocess.DEVNULL,
    )
    return proc, json.loads(out.read_text())


def test_the_slice_is_the_eight_robot_swap_one_random_trap_and_the_paper_trap(quick):
    _, doc = quick
    assert QUICK_PLAN == "swap-8:3,trap-random:1,nonconvex-paper:1"
    assert [(r["variant"], r["family"], r["seed"]) for r in doc["runs"]] == [
        ("ce-cbf", "swap-8", 0),
        ("ce-cbf", "swap-8", 1),
        ("ce-cbf", "swap-8", 2),
        ("ce-cbf", "trap-random", 0),
        ("ce-cbf", "nonconvex-paper", 0),
    ]


def test_the_default_filter_solves_every_run_of_the_slice(quick):
    proc, doc = quick
    failed = [
        f"{r['family']} seed {r['seed']}: {r['metrics']}"
        for r in doc["runs"]
        if not r["metrics"]["success"]
    ]
    assert failed == [], proc.stderr[-2000:]
    assert all(row["contacts"] == 0 and row["success_pct"] == 100.0 for row in doc["rows"])
    assert proc.returncode == 0, proc.stderr[-2000:]


@pytest.fixture(scope="module")
def quick_in_process(tmp_path_factory):
    out = tmp_path_factory.mktemp("quick-local") / "quick.json"
    proc = subprocess.run(
        [sys.executable, "-m", "tools.suite.suite", "--quick", "--in-process", "--json", str(out)],
        capture_output=True,
        text=True,
        timeout=600,
        stdin=subprocess.DEVNULL,
    )
    return proc, json.loads(out.read_text())


def test_in_process_the_slice_has_the_same_outcomes_as_through_the_stack(quick, quick_in_process):
    (_, stack), (proc, local) = quick, quick_in_process
    assert proc.returncode == 0, proc.stderr[-2000:]
    for a, b in zip(stack["runs"], local["runs"], strict=True):
        label = f"{a['family']} s{a['seed']}"
        assert a["metrics"]["success"] == b["metrics"]["success"], label
        dt = 0.02
        for ra, rb in zip(a["summary"]["robots"], b["summary"]["robots"], strict=True):
            assert ra["reached"] == rb["reached"], (label, ra["name"])
            if ra["reached"]:
                assert abs(ra["t_reach"] - rb["t_reach"]) <= dt + 1e-9, (label, ra["name"])
            assert ra["failure"] == rb["failure"], (label, ra["name"])


def test_in_process_summaries_have_the_worlds_schema(quick, quick_in_process):
    (_, stack), (_, local) = quick, quick_in_process
    a, b = stack["runs"][0]["summary"], local["runs"][0]["summary"]
    # the launcher adds its own fields (wall time, record, log, endpoint, process failures)
    launcher = {"world_wall_s", "record", "log", "endpoint", "process_failures"}
    assert set(a) - launcher == set(b)
    assert set(a["robots"][0]) == set(b["robots"][0])
    assert b["clock"] == "in-process"
