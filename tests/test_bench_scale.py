"""zencbf bench scale: one small run through the stack on each wire gives every figure.

Only counts and structure are asserted, never a speed: the figures themselves depend on
what else the machine runs.
"""

from __future__ import annotations

import pytest

from agents import registry
from agents.controller import Observation
from schemas.scenario import ScenarioError
from tools.bench.scale import measure, table

DT = 0.02  # the swap scenario's tick (s)
NULL = "tools.bench.null_controller:ZeroCommand"


@pytest.mark.stack
@pytest.mark.parametrize(("wire", "controller"), [("ros2", None), ("bridge", NULL)])
def test_measure_two_robots_gives_every_figure(wire: str, controller: str | None) -> None:
    row = measure(2, 4.0, wire, controller)
    assert "error" not in row, row
    # The world waits for the sampler's clock subscription before tick 0 and runs to the
    # end, so the readings are taken at the first clocks at or past 1 s and 3 s
    # (simulated): nothing of the window is missed, however slowly the run goes.
    t1, t2 = row["window_s"]
    assert 1.0 - 1e-9 <= t1 < 1.0 + DT + 1e-9, row["window_s"]
    assert 3.0 - 1e-9 <= t2 < 3.0 + DT + 1e-9, row["window_s"]
    assert row["window_ticks"] == round((t2 - t1) / DT)
    assert row["realtime_factor"] > 0 and row["window_rtf"] > 0
    assert row["latency_p50_ms"] <= row["latency_p99_ms"]
    cpu = row["cpu_ms_per_robot_step"]
    assert set(cpu) == {"world", "router", "agents"}
    # the world and the agents did work in the window (~100 steps each; the router may
    # use less than one clock tick of CPU time), and the split adds up
    assert cpu["world"] > 0 and cpu["agents"] > 0 and cpu["router"] >= 0, cpu
    assert abs(sum(cpu.values()) - row["cpu_ms_per_robot_step_total"]) < 1e-9
    assert row["switches_per_robot_step"]["agents"] > 0
    threads = row["agent_threads_ms_per_robot_step"]
    assert any(name.startswith("rx-") for name in threads), threads  # Zenoh's receiving threads
    assert sum(threads.values()) > 0
    assert row["rss_mib_per_agent"] > 10
    assert 0 < row["private_mib_per_agent"] <= row["rss_mib_per_agent"]
    assert f"| 2 | {row['window_rtf']:.2f}x" in table([row])


def test_the_null_controller_answers_zero_through_the_registry() -> None:
    ctl = registry.build(NULL, {})
    ctl.reset(seed=0)
    cmd = ctl.step(Observation.example())
    assert (cmd.v, cmd.omega, cmd.status) == (0.0, 0.0, "null")


def test_an_unknown_controller_is_refused_before_any_process_starts() -> None:
    with pytest.raises(ScenarioError, match="no_such_module"):
        measure(2, 4.0, controller="no_such_module:Nope")
