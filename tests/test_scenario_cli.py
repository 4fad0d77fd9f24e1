"""The `zencbf scenarios` and `zencbf scenario swap` commands."""

from __future__ import annotations

from schemas.scenario import builtin_names, parse_scenario
from tools.cli import main


def test_scenarios_lists_every_builtin(capsys):
    assert main(["scenarios"]) == 0
    listed = [line.split()[0] for line in capsys.readouterr().out.splitlines()]
    assert listed == builtin_names()


def test_scenarios_prints_a_builtins_toml_that_parses(capsys):
    assert main(["scenarios", "swap4", "--toml"]) == 0
    assert parse_scenario(capsys.readouterr().out, source="stdout").name == "swap4"


def test_an_invalid_scenario_file_exits_2_naming_the_key(tmp_path, capsys):
    bad = tmp_path / "bad.toml"
    bad.write_text(
        'name = "x"\nduration = 1.0\n[[robots]]\nname = "a"\nstart = [0, 0]\ngoal = [1, 1]\n'
    )
    assert main(["scenarios", str(bad)]) == 2
    assert (
        "robots[0].start: expected [x, y, heading] of 3 numbers, got 2" in capsys.readouterr().err
    )


def test_scenario_swap_prints_a_valid_scenario(capsys):
    assert main(["scenario", "swap", "--n", "6", "--radius", "1.0", "--perturb", "0.05"]) == 0
    s = parse_scenario(capsys.readouterr().out, source="stdout")
    assert s.name == "swap6" and len(s.robots) == 6


def test_scenario_swap_refuses_overlapping_robots_with_exit_2(capsys):
    assert main(["scenario", "swap", "--n", "20", "--radius", "0.5"]) == 2
    assert "use --radius >=" in capsys.readouterr().err
