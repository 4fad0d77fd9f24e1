"""The filter in closed loop with a faulty LiDAR, in process (tools/launch/local.py).

The Robotarium model's range noise and dropout leave swap4 and nonconvex safe and
successful. Its outliers (1.4 % of rays at a uniformly random range: about five phantom
returns per scan, the nearest typically under 0.1 m away) drive h below zero for the
published filter, which reads raw scans (``ce-cbf-paper``: the QP is infeasible in over
80 % of the steps). The default ``ce-cbf`` rejects them (:mod:`agents.scan_filter`) and
keeps both scenes safe and successful with the full model.
"""

from __future__ import annotations

import pytest

from schemas.scenario import Scenario, load_scenario
from tools.launch.local import run_local


def closed_loop(scenario: Scenario) -> dict[str, object]:
    """Run ``scenario`` in process (:func:`tools.launch.local.run_local`, each robot seeded by its
    name as in its agent process) until every goal is reached or time is up."""
    return run_local(scenario)


@pytest.mark.parametrize("seed", [0, 1])
@pytest.mark.parametrize("name", ["swap4", "nonconvex"])
def test_robotarium_noise_and_dropout_keep_the_run_safe_and_successful(name, seed):
    # Every goal within the run and no contact, as with the full model below. Not the
    # scene's reach expectation (swap4: 15 s, for the clean scan): with noise and dropout
    # swap4 takes 14.2-15.5 s over LiDAR seeds 0-5 (4 of 12 runs over 15 s with or
    # without outliers, at 2e8f5c9), so that bound passed or failed by the seed's luck.
    s = load_scenario(name).with_overrides(
        lidar={"model": "robotarium", "outliers": 0.0, "seed": seed}
    )
    summary = closed_loop(s)
    assert summary["contacts"] == 0
    assert summary["all_reached_at"] is not None


@pytest.mark.parametrize("seed", [0, 1, 2])
@pytest.mark.parametrize("name", ["swap4", "nonconvex"])
def test_the_full_robotarium_model_keeps_the_default_filter_safe_and_successful(name, seed):
    # Every goal within the run and no contact (issue 6). Not the scene's 45 s reach
    # expectation: ce-cbf's stall escape costs ~14 s in the paper's trap (filter-history.md),
    # and with outliers the trap takes 43-46 s.
    s = load_scenario(name).with_overrides(lidar={"model": "robotarium", "seed": seed})
    summary = closed_loop(s)
    assert summary["contacts"] == 0
    assert summary["all_reached_at"] is not None
