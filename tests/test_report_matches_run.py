"""``zencbf report`` recomputes a run's summary from its log alone, and agrees with the run."""

from __future__ import annotations

import json

import pytest

from tests.stack import zencbf

pytestmark = pytest.mark.stack


@pytest.mark.parametrize("scenario", ["swap4", "nonconvex"])
def test_report_of_the_log_matches_the_runs_own_summary(tmp_path, scenario):
    log, summary = tmp_path / "run.mcap", tmp_path / "summary.json"
    run = zencbf(
        "run",
        scenario,
        "--quiet",
        "--record",
        str(log),
        "--runs-dir",
        str(tmp_path),
        "--summary",
        str(summary),
    )
    assert run.returncode == 0, run.stderr
    rep = zencbf("report", str(log), "--json")
    assert rep.returncode == 0, rep.stderr
    ours, theirs = json.loads(rep.stdout), json.loads(summary.read_text())
    assert ours["complete"]
    for key in ("scenario", "variant", "success", "contacts", "expect_ok"):
        assert ours[key] == theirs[key], key
    assert ours["sim_s"] == pytest.approx(theirs["sim_s"], abs=1e-9)
    for a, b in zip(ours["robots"], theirs["robots"], strict=True):
        assert a["name"] == b["name"]
        for key in ("reached", "contacts", "agent_lost", "restarts"):
            assert a[key] == b[key], (a["name"], key)
        for key in ("t_reach", "min_clearance", "path_length", "circulation_s", "final_distance"):
            assert a[key] == pytest.approx(b[key], abs=1e-9), (a["name"], key)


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
