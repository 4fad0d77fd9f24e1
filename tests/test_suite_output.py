"""Shape of the suite's markdown, JSON and progress output."""

from __future__ import annotations

import io
import json
import subprocess
from pathlib import Path

from tools.suite.suite import (
    ProgressBar,
    aggregate,
    machine,
    markdown_report,
    markdown_table,
    overview_table,
    plan_runs,
    write_outputs,
)
from world.outcome import Smoothness, smoothness


def _result(variant: str, family: str, seed: int, success: bool) -> dict:
    return {
        "variant": variant,
        "family": family,
        "seed": seed,
        "wall_s": 4.0,
        "metrics": {
            "ran": True,
            "success": success,
            "contacts": 0 if success else 1,
            "min_clearance": 0.15,
            "t_goal": [9.0] if success else [],
            "slowdown": [0.7],
            "deadlocks": 0 if success else 1,
            "livelocks": 0,
            "controller_faults": 0,
            "sim_s": 9.0,
            # 100 ticks (2 s): |dv| 1 m/s, |d omega| 20 rad/s in all, jerks of 50 m/s^3,
            # 3 hold switches, 4 mode switches
            "smoothness": smoothness(
                [
                    Smoothness(
                        100,
                        2.0,
                        1.0,
                        20.0,
                        100 * 50.0**2,
                        0.0,
                        record_s=2.0,
                        hold_switches=3,
                        mode_s=2.0,
                        mode_switches=4,
                    )
                ]
            ),
        },
        "robots": [],
        "summary": {"scenario": f"{family}_s{seed}", "success": success, "robots": []},
    }


RESULTS = [
    _result("ce-cbf", "swap-2", 0, True),
    _result("ce-cbf", "doorway", 0, True),
    _result("cbf-qp", "swap-2", 0, False),
    _result("cbf-qp", "doorway", 0, False),
]


def _cells(line: str) -> list[str]:
    return [c.strip() for c in line.strip().strip("|").split("|")]


def test_markdown_table_has_a_header_and_one_line_per_variant_and_family():
    lines = markdown_table(aggregate(RESULTS)).splitlines()
    assert len(lines) == 2 + 4
    assert _cells(lines[0]) == [
        "variant",
        "family",
        "runs",
        "success",
        "contacts",
        "min clearance (m)",
        "mean t_goal (s)",
        "slowdown",
        "deadlocks",
        "livelocks",
        "hold sw/min",
        "mode sw/min",
        "mean abs dv (m/s²)",
        "mean abs dω (rad/s²)",
        "RMS jerk (m/s³)",
        "wall (s)",
    ]
    assert _cells(lines[2]) == [
        "ce-cbf",
        "swap-2",
        "1",
        "100 %",
        "0",
        "0.150",
        "9.0",
        "0.70",
        "0",
        "0",
        "90.0",
        "120.0",
        "0.50",
        "10.0",
        "50",
        "4",
    ]  # noqa: E501
    assert _cells(lines[4])[:5] == ["cbf-qp", "swap-2", "1", "0 %", "1"]
    assert _cells(lines[4])[6] == "-"


def test_overview_has_families_as_lines_and_variants_as_columns():
    lines = overview_table(aggregate(RESULTS)).splitlines()
    assert _cells(lines[0]) == ["family", "ce-cbf", "cbf-qp"]
    assert _cells(lines[2]) == ["swap-2", "100 % (0)", "0 % (1)"]
    assert _cells(lines[3]) == ["doorway", "100 % (0)", "0 % (1)"]


def test_overview_says_how_many_runs_did_not_start():
    not_run = {**_result("ce-cbf", "swap-2", 1, False), "metrics": {"ran": False, "success": False}}
    lines = overview_table(aggregate([RESULTS[0], not_run])).splitlines()
    assert _cells(lines[2]) == ["swap-2", "50 % (0), 1 of 2 did not run"]


def test_report_names_the_machine_and_the_command():
    meta = {
        "command": "zencbf suite --quick",
        "machine": {"cpu": "Some CPU", "cores": 2, "commit": "abc1234"},
        "runs_done": 4,
        "runs_total": 4,
        "wall_s": 16.0,
    }
    text = markdown_report(aggregate(RESULTS), meta)
    assert "`zencbf suite --quick`" in text and "Some CPU, 2 cores" in text
    assert "commit abc1234" in text and "4/4 runs" in text and "(partial)" not in text


def test_the_machine_stamp_names_uncommitted_changes_to_the_code_that_runs(tmp_path):
    def git(*args):
        subprocess.run(["git", *args], cwd=tmp_path, check=True, capture_output=True)

    (tmp_path / "agents").mkdir()
    (tmp_path / "agents" / "filter.py").write_text("A = 1\n")
    (tmp_path / "README.md").write_text("r\n")
    git("init", "-q")
    git("add", ".")
    git("-c", "user.name=t", "-c", "user.email=t@t", "commit", "-qm", "init")
    assert machine(tmp_path)["uncommitted"] == []
    (tmp_path / "agents" / "filter.py").write_text("A = 2\n")
    (tmp_path / "README.md").write_text("changed, but not code that runs\n")
    assert machine(tmp_path)["uncommitted"] == ["agents/filter.py"]


def test_this_checkout_is_the_one_stamped():
    here = Path(__file__).resolve().parents[1]
    head = subprocess.run(
        ["git", "rev-parse", "--short", "HEAD"], cwd=here, capture_output=True, text=True
    ).stdout.strip()
    assert machine()["commit"] == (head or None)


def test_json_holds_meta_rows_and_every_runs_summary(tmp_path):
    path, md = tmp_path / "suite.json", tmp_path / "suite.md"
    write_outputs(RESULTS, {"partial": False}, json_path=path, md_path=md)
    doc = json.loads(path.read_text())
    assert set(doc) == {"meta", "rows", "runs"}
    assert len(doc["rows"]) == 4 and len(doc["runs"]) == 4
    assert [r["summary"]["scenario"] for r in doc["runs"]] == [
        "swap-2_s0",
        "doorway_s0",
        "swap-2_s0",
        "doorway_s0",
    ]
    assert md.read_text().startswith("# zencbf suite")


def test_plan_is_variant_major_then_family_then_seed():
    specs = plan_runs(["a", "b"], [("swap-2", 2), ("doorway", 1)])
    assert [(s.variant, s.family, s.seed) for s in specs] == [
        ("a", "swap-2", 0),
        ("a", "swap-2", 1),
        ("a", "doorway", 0),
        ("b", "swap-2", 0),
        ("b", "swap-2", 1),
        ("b", "doorway", 0),
    ]


def test_progress_off_a_terminal_prints_one_line_per_finished_run_with_an_eta():
    out = io.StringIO()
    bar = ProgressBar([1.0, 1.0, 2.0], stream=out)
    bar.start()
    bar.began("run a")
    bar.finished(0, "run a: ok")
    bar.finished(1, "run b: ok")
    bar.stop()
    lines = out.getvalue().splitlines()
    assert len(lines) == 2
    assert lines[0].startswith("run a: ok") and "1/3 runs" in lines[0] and "ETA" in lines[0]
    assert "2/3 runs" in lines[1]


def test_eta_weighs_the_runs_left_by_their_cost():
    bar = ProgressBar([1.0, 1.0, 2.0], stream=io.StringIO())
    assert bar.eta() is None
    bar.t0 -= 10.0  # the first run (cost 1) took 10 s
    bar.finished(0, "")
    assert 29.0 < bar.eta() < 31.5  # 3 cost units left at 10 s each


def _fake_execute(failing: set[str]):
    def execute(spec, *, in_process=False, sets=None, wire="bridge", actuator=None):
        ok = spec.variant not in failing
        result = _result(spec.variant, spec.family, spec.seed, ok)
        return {**result, "exit_code": 0 if ok else 1, "robots_n": 2, "scenario": "x"}

    return execute


def _main(argv):
    import argparse

    from tools.suite import suite

    parser = argparse.ArgumentParser()
    suite.add_arguments(parser)
    return suite.main(parser.parse_args(argv))


def test_command_writes_both_files_and_exits_0_when_every_run_succeeds(tmp_path, monkeypatch):
    from tools.suite import suite

    monkeypatch.setattr(suite, "execute", _fake_execute(set()))
    args = ["--families", "swap-2:2", "--variants", "ce-cbf"]
    assert _main([*args, "--json", str(tmp_path / "s.json"), "--md", str(tmp_path / "s.md")]) == 0
    doc = json.loads((tmp_path / "s.json").read_text())
    assert doc["meta"]["partial"] is False and doc["meta"]["runs_done"] == 2
    assert "| ce-cbf | swap-2 | 2 | 100 % |" in (tmp_path / "s.md").read_text()


def test_command_exits_1_only_when_a_required_variant_fails(monkeypatch, capsys):
    from tools.suite import suite

    monkeypatch.setattr(suite, "execute", _fake_execute({"cbf-qp"}))
    args = ["--families", "swap-2:1", "--variants", "ce-cbf,cbf-qp"]
    assert _main(args) == 1
    assert "failed: cbf-qp swap-2 seed 0" in capsys.readouterr().err
    assert _main([*args, "--require", "ce-cbf"]) == 0


def test_command_refuses_an_unknown_variant_or_family(capsys):
    assert _main(["--variants", "ce-cbf,nope"]) == 2
    assert "unknown controller 'nope'" in capsys.readouterr().err
    assert _main(["--families", "swap-5"]) == 2
    assert "unknown family 'swap-5'" in capsys.readouterr().err


def test_quick_is_the_ci_slice(capsys):
    assert _main(["--quick", "--list"]) == 0
    lines = capsys.readouterr().out.splitlines()
    assert [line.split(":")[0] for line in lines] == [
        "ce-cbf swap-8 s0",
        "ce-cbf swap-8 s1",
        "ce-cbf swap-8 s2",
        "ce-cbf trap-random s0",
        "ce-cbf nonconvex-paper s0",
    ]


def test_actuator_runs_every_scene_with_that_model(capsys):
    from tools.suite import suite

    ideal = suite.execute(suite.RunSpec("ce-cbf", "swap-2", 0), in_process=True)
    burger = suite.execute(
        suite.RunSpec("ce-cbf", "swap-2", 0), in_process=True, actuator="turtlebot3-burger"
    )
    assert ideal["metrics"]["success"] and burger["metrics"]["success"]
    assert burger["metrics"]["t_goal"] != ideal["metrics"]["t_goal"]
    assert _main(["--actuator", "segway", "--families", "swap-2:1"]) == 2
    assert "unknown model 'segway'" in capsys.readouterr().err
