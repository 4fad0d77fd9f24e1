"""`zencbf bench world`: runs and reports JSON (speed targets are checked by hand, not here)."""

from __future__ import annotations

import json

from tools.cli import main


def test_bench_world_reports_json(capsys):
    assert main(["bench", "world", "--robots", "4", "--steps", "5", "--warmup", "1", "--json"]) == 0
    out = json.loads(capsys.readouterr().out)
    assert out["robots"] == 4 and out["p99_ms"] >= out["median_ms"] > 0


def test_bench_world_splits_the_cpu_per_robot_step(capsys):
    assert main(["bench", "world", "--robots", "3", "--steps", "4", "--warmup", "0", "--json"]) == 0
    cpu = json.loads(capsys.readouterr().out)["cpu_us_per_robot_step"]
    assert set(cpu) == {"physics", "scans", "encode", "total"}
    assert all(v >= 0 for v in cpu.values())
    assert abs(cpu["total"] - cpu["physics"] - cpu["scans"] - cpu["encode"]) < 1e-9
