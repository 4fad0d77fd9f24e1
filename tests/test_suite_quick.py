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

from tools.suite import QUICK_PLAN

pytestmark = pytest.mark.stack


@pytest.fixture(scope="module", params=["bridge", "ros2"])
def quick(request, tmp_path_factory):
    out = tmp_path_factory.mktemp("quick") / "quick.json"
    proc = subprocess.run(
        [
            sys.executable,
            "-m",
            "tools.suite",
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
