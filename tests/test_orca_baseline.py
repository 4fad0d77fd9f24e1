"""The ORCA baseline (tools/suite/orca.py) and its columns in the suite (--baseline orca)."""

from __future__ import annotations

import json
import math
import sys

import pytest

from tools.suite import suite
from tools.suite.families import generate
from tools.suite.orca import BaselineError, run_orca


def test_two_robots_pass_each_other_at_the_speed_limit():
    sc = generate("swap-2", 1)
    r = run_orca(sc)
    assert r["success"] and r["contacts"] == 0 and r["min_clearance"] > -1e-6
    trip = max(math.dist(x.start[:2], x.goal) for x in sc.robots)
    # no faster than 0.2 m/s, and not much slower (the detour around the other robot)
    assert trip / 0.2 - 0.3 <= r["makespan"] <= trip / 0.2 * 1.2


def test_walls_are_obstacles_to_orca():
    r = run_orca(generate("corridor-headon", 0))
    assert r["success"] and r["contacts"] == 0 and r["reached"] == 2


def test_a_lower_speed_limit_takes_longer():
    sc = generate("swap-2", 1)
    assert run_orca(sc, max_speed=0.1)["makespan"] > run_orca(sc)["makespan"] * 1.8


def test_without_pyrvo_the_baseline_says_how_to_install_it(monkeypatch):
    monkeypatch.setitem(sys.modules, "pyrvo", None)
    with pytest.raises(BaselineError, match="pip install"):
        run_orca(generate("swap-2", 0))


def _result(variant, family, seed, makespan):
    return {
        "variant": variant,
        "family": family,
        "seed": seed,
        "metrics": {"ran": True, "makespan": makespan},
    }


def test_the_ratio_is_of_the_medians_over_the_seeds_both_finished():
    results = [
        _result("ce-cbf", "doorway", 0, 30.0),
        _result("ce-cbf", "doorway", 1, 40.0),
        _result("ce-cbf", "doorway", 2, None),
    ]
    baseline = [
        {"family": "doorway", "seed": 0, "makespan": 15.0, "success": True, "contacts": 0},
        {"family": "doorway", "seed": 1, "makespan": None, "success": False, "contacts": 0},
        {"family": "doorway", "seed": 2, "makespan": 10.0, "success": True, "contacts": 0},
    ]
    line = suite.baseline_table(results, baseline).splitlines()[2]
    cells = [c.strip() for c in line.strip("|").split("|")]
    # ORCA 2/3, median of 15 and 10; ce-cbf median of 30 and 40; both finished seed 0 only
    assert cells == ["doorway", "2/3", "0", "12.5", "35.0", "2.00 (1)"]


def test_the_suite_adds_the_orca_columns_and_labels_it_an_oracle(tmp_path, capsys):
    md, js = tmp_path / "s.md", tmp_path / "s.json"
    argv = ["--families", "swap-2:1", "--variants", "ce-cbf", "--in-process", "--baseline", "orca"]
    parser = __import__("argparse").ArgumentParser()
    suite.add_arguments(parser)
    assert suite.main(parser.parse_args([*argv, "--md", str(md), "--json", str(js)])) == 0
    text = md.read_text()
    assert "## Baseline: ORCA (oracle)" in text and "ORCA is an oracle" in text
    assert "| swap-2 | 1/1 | 0 |" in text
    doc = json.loads(js.read_text())
    assert doc["baseline"][0]["baseline"] == "orca" and doc["baseline"][0]["success"]
    assert "ce-cbf / ORCA" in capsys.readouterr().out


def test_non_reacting_robots_stay_blind_under_orca():
    sc = generate("traffic", 0)
    r = run_orca(sc)
    for spec, robot in zip(sc.robots[1:], r["robots"][1:], strict=True):
        trip = math.dist(spec.start[:2], spec.goal)
        # straight at 0.1 m/s, slowing only on the last centimetres
        assert robot["t_reach"] == pytest.approx((trip - 0.05) / 0.1, abs=0.6)
