"""One tiny real suite through the distributed stack: swap-2, one seed, two variants."""

from __future__ import annotations

import json
import subprocess
import sys

import pytest

pytestmark = pytest.mark.stack


def _suite(*args: str) -> subprocess.CompletedProcess:
    return subprocess.run(
        [sys.executable, "-m", "tools.suite.suite", *args],
        capture_output=True,
        text=True,
        timeout=240,
        stdin=subprocess.DEVNULL,
    )


@pytest.fixture(scope="module")
def swap2(tmp_path_factory):
    out = tmp_path_factory.mktemp("suite")
    proc = _suite(
        "--families", "swap-2:1",
        "--variants", "ce-cbf,cbf-qp",
        "--json", str(out / "suite.json"),
        "--md", str(out / "suite.md"),
    )  # fmt: skip
    return proc, json.loads((out / "suite.json").read_text()), (out / "suite.md").read_text()


def test_the_suite_runs_every_variant_and_writes_json_and_markdown(swap2):
    proc, doc, md = swap2
    assert [(r["variant"], r["family"], r["seed"]) for r in doc["runs"]] == [
        ("ce-cbf", "swap-2", 0),
        ("cbf-qp", "swap-2", 0),
    ]
    assert doc["meta"]["partial"] is False and doc["meta"]["runs_done"] == 2
    assert all(r["summary"]["scenario"] == "swap2_s0" for r in doc["runs"])
    assert "| ce-cbf | swap-2 | 1 | 100 % | 0 |" in md
    assert "2/2 runs" in proc.stderr


def test_ce_cbf_solves_the_two_robot_swap_and_the_plain_cbf_qp_deadlocks(swap2):
    _, doc, _ = swap2
    ce, qp = doc["rows"]
    assert (ce["success_pct"], ce["contacts"], ce["deadlocks"]) == (100.0, 0, 0)
    assert 0.0 < ce["slowdown"] < 1.0 and ce["mean_t_goal"] is not None
    assert (qp["success_pct"], qp["deadlocks"], qp["livelocks"]) == (0.0, 2, 0)


def test_exit_status_is_1_when_a_required_variant_failed(swap2):
    proc, _, _ = swap2
    assert proc.returncode == 1
    assert "failed: cbf-qp swap-2 seed 0" in proc.stderr
