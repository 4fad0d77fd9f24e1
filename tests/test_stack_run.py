"""``zencbf run``: exit codes, summary fields, determinism, and clean shutdown."""

from __future__ import annotations

import json

import pytest

from tests.stack import run_summary, zencbf

pytestmark = pytest.mark.stack

SUMMARY_KEYS = {"scenario", "variant", "success", "sim_s", "wall_s", "robots"}
ROBOT_KEYS = {
    "name",
    "reached",
    "t_reach",
    "min_clearance",
    "contacts",
    "path_length",
    "circulation_s",
}


def test_summary_has_the_documented_fields(tmp_path):
    code, s = run_summary(tmp_path, "headon2")
    assert code == 0
    assert SUMMARY_KEYS <= s.keys()
    assert s["variant"] == "ce-cbf"
    for r in s["robots"]:
        assert ROBOT_KEYS <= r.keys()


def test_lockstep_runs_are_deterministic(tmp_path):
    _, first = run_summary(tmp_path / "a", "swap4", "--duration", "4")
    _, second = run_summary(tmp_path / "b", "swap4", "--duration", "4")
    strip = ("name", "min_clearance", "path_length", "circulation_s", "final_distance")
    assert [{k: r[k] for k in strip} for r in first["robots"]] == [
        {k: r[k] for k in strip} for r in second["robots"]
    ]


def test_duration_override_ends_the_run_in_simulated_time(tmp_path):
    code, s = run_summary(tmp_path, "swap4", "--duration", "2")
    assert code == 1  # nobody can reach within 2 s, so [expect] fails
    assert s["sim_s"] == pytest.approx(2.0)


def test_broken_scenario_file_is_refused_with_its_key_path(tmp_path):
    bad = tmp_path / "bad.toml"
    bad.write_text(
        'name = "bad"\nduration = 5.0\n[[robots]]\nname = "tb0"\nstart = [0.0, 0.0]\n'
        "goal = [1.0, 0.0]\n"
    )
    proc = zencbf("run", str(bad), "--quiet", "--no-record", "--runs-dir", str(tmp_path))
    assert proc.returncode == 2
    assert "robots[0].start" in proc.stderr


def test_unknown_variant_is_refused_before_anything_starts(tmp_path):
    proc = zencbf(
        "run", "swap4", "--variant", "nope", "--quiet", "--no-record", "--runs-dir", str(tmp_path)
    )
    assert proc.returncode == 2
    assert "variant" in proc.stderr


def test_delayed_5hz_scans_still_resolve_swap4(tmp_path):
    text = zencbf("scenarios", "swap4", "--toml").stdout
    assert "period = 0.02\n" in text
    text = text.replace("period = 0.02\n", "period = 0.2\ndelay = 0.04\n", 1)
    path = tmp_path / "swap4_slow_lidar.toml"
    path.write_text(text)
    # A generous lockstep timeout: a tick unanswered for 30 s is an agent waiting for a scan
    # that never comes, not a busy machine.
    code, s = run_summary(tmp_path, str(path), "--timeout", "30")
    assert code == 0, s["violations"]
    assert all(r["reached"] for r in s["robots"]) and s["contacts"] == 0
    print(f"world_wall_s {s['world_wall_s']:.2f}, timeouts {[r['timeouts'] for r in s['robots']]}")
    assert all(r["timeouts"] == 0 for r in s["robots"])


def test_secure_run_completes_under_the_generated_acl(tmp_path):
    code, s = run_summary(tmp_path, "swap4", "--secure")
    assert code == 0, s["violations"]
    assert all(r["reached"] for r in s["robots"]) and s["contacts"] == 0


def test_secure_refuses_an_outside_router(tmp_path):
    proc = zencbf(
        "run",
        "swap4",
        "--secure",
        "--connect",
        "tcp/127.0.0.1:7447",
        "--quiet",
        "--no-record",
        "--runs-dir",
        str(tmp_path),
    )
    assert proc.returncode == 2 and "--secure" in proc.stderr


def test_robots_in_one_world_can_run_different_variants(tmp_path):
    text = zencbf("scenarios", "headon2", "--toml").stdout
    marker = "goal = [-0.75, 0.0]\n"
    assert marker in text
    path = tmp_path / "mixed_variants.toml"
    path.write_text(text.replace(marker, marker + 'filter = { variant = "cbf-qp" }\n', 1))
    code, s = run_summary(tmp_path, str(path))
    assert [r["variant"] for r in s["robots"]] == ["ce-cbf", "cbf-qp"]
    assert s["variant"] == "cbf-qp,ce-cbf"
    assert s["contacts"] == 0


def test_the_worlds_smoothness_figures_are_the_in_process_runners(tmp_path):
    """The world books every command it applies (world/outcome.py); in lockstep the stack
    applies the same commands as tools.launch.local.run_local, so the figures agree."""
    from schemas.scenario import load_scenario
    from tools.launch.local import run_local

    _, s = run_summary(tmp_path, "headon2")
    local = run_local(load_scenario("headon2"))
    for key, value in local["smoothness"].items():
        assert s["smoothness"][key] == pytest.approx(value, rel=1e-6, abs=1e-9), key
    assert s["smoothness"]["steps"] > 0 and s["smoothness"]["dv_per_s"] > 0
    for r in s["robots"]:
        assert r["smoothness"]["command_s"] == pytest.approx(r["t_reach"], abs=0.021)


def test_the_recorded_filter_records_carry_the_modes_of_the_in_process_run(tmp_path):
    """The mode, circulation sense and transition event of every ce-cbf step travel in the
    FilterRecord: the log of a lockstep stack run holds, step for step, what the same
    controllers answer in process (swap4 at ell 0.18 m, static row, yields, pushes and
    holds, in both senses)."""
    from schemas.scenario import load_scenario
    from tools.launch.local import run_local
    from tools.log.report import summarize
    from tools.log.runlog import load_run

    local: dict[tuple[str, float], tuple[str, int, str]] = {}

    def keep(_tick, robot, obs, cmd) -> None:
        local[(robot, round(obs.stamp, 9))] = (cmd.mode, cmd.sense, cmd.event)

    from tools.launch.controllers import with_controllers

    # at the published ell 0.18 m and with static obstacles assumed (with the smoothness
    # term and the hold dwell of today's default), where swap4 passes through every mode
    # (at ce-cbf's own 0.14 m the robots only hold, and at 0.18 m with the motion row they
    # do not arrive)
    sets = {"gp_length_scale": 0.18, "motion": 0.0}
    scenario, _ = with_controllers(load_scenario("swap4"), sets=sets)
    run_local(scenario, on_step=keep)
    log = tmp_path / "run.mcap"
    summary = tmp_path / "summary.json"
    proc = zencbf(
        "run", "swap4", "--quiet", "--record", str(log), "--runs-dir", str(tmp_path),
        "--summary", str(summary), "--set", "gp_length_scale=0.18", "--set", "motion=0",
    )  # fmt: skip
    assert proc.returncode == 0, proc.stderr
    run = load_run(log)
    recorded = {
        (name, round(float(row[0]), 9)): (str(mode), int(row[7]), str(event))
        for name, s in run.robots.items()
        for row, mode, event in zip(s.filter, s.mode, s.event, strict=True)
    }
    assert local.items() <= recorded.items()
    assert {m for m, _, _ in local.values()} >= {"free", "hold", "yield", "push"}
    assert {s for _, s, _ in local.values()} == {1, -1}
    # the log's own count of mode switches (`zencbf report`) is the world's (one
    # definition: world.outcome)
    counted = {r["name"]: r["smoothness"] for r in summarize(run)["robots"]}
    for r in json.loads(summary.read_text())["robots"]:
        ours = counted[r["name"]]
        assert ours["mode_switches"] == r["smoothness"]["mode_switches"] > 0, r["name"]
        assert ours["mode_switches_per_min"] == pytest.approx(
            r["smoothness"]["mode_switches_per_min"]
        )
