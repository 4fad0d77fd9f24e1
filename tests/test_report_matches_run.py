"""``zencbf report`` recomputes a run's summary from its log alone, and agrees with the run."""

from __future__ import annotations

import json

import pytest

from tests.stack import assert_report_matches, zencbf

pytestmark = pytest.mark.stack


@pytest.mark.parametrize("variant", ["ce-cbf", "ce-cbf-paper", "circulation", "cbf-qp"])
def test_report_of_the_log_matches_the_runs_own_summary(tmp_path, variant):
    _, summary = assert_report_matches(tmp_path, "swap4", "--variant", variant)
    assert summary["variant"] == variant


def test_report_matches_the_run_of_the_paper_trap(tmp_path):
    assert_report_matches(tmp_path, "nonconvex")
    # the same log's holds: the first, +pi/2 along the back wall, ends by a stall
    # (mechanism 4), and the robot then leaves the trap the other way
    rep = zencbf("report", str(tmp_path / "run.mcap"), "--json", "--holds")
    assert rep.returncode == 0, rep.stderr
    first, *later = json.loads(rep.stdout)["holds"]["tb0"]
    assert (first["sense"], first["ended_by"]) == (1, "stall")
    assert first["farthest"] > first["start_distance"] + 0.5  # led back along the wall
    assert all(h["start"] >= first["end"] for h in later)


def test_report_matches_the_run_of_a_deadlocked_variant(tmp_path):
    _, summary = assert_report_matches(tmp_path, "nonconvex", "--variant", "cbf-qp")
    assert summary["deadlocks"] == 1 and summary["robots"][0]["failure"] == "deadlock"


def test_report_prints_the_run_table(tmp_path):
    log = tmp_path / "run.mcap"
    assert (
        zencbf(
            "run", "headon2", "--quiet", "--record", str(log), "--runs-dir", str(tmp_path)
        ).returncode
        == 0
    )
    rep = zencbf("report", str(log))
    assert rep.returncode == 0
    assert "tb0" in rep.stdout and "tb1" in rep.stdout and "success" in rep.stdout


def test_report_of_a_file_that_is_not_mcap_is_a_clear_error(tmp_path):
    bad = tmp_path / "notes.mcap"
    bad.write_text("hello")
    rep = zencbf("report", str(bad))
    assert rep.returncode == 2
    assert "error:" in rep.stderr and "notes.mcap" in rep.stderr
