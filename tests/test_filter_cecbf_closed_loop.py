"""ce-cbf in closed loop, in process (tools/launch/local.py: the stack's loop without Zenoh).

The runs are suite scenes where the published filter (``ce-cbf-paper``) fails and the
default solves them (docs/filter.md): every robot at its goal, no contact, the
bodies never closer than 0 m.
"""

from __future__ import annotations

from collections.abc import Callable

import pytest

from agents.standstill import robot_seed
from tools.launch.controllers import with_controllers
from tools.launch.local import run_local
from tools.suite.families import generate


def run(
    family: str,
    seed: int,
    variant: str,
    *,
    seed_of: Callable[[str], int] = robot_seed,
    actuator: str | None = None,
    sets: dict[str, float] | None = None,
) -> dict[str, object]:
    """Scenario ``seed`` of ``family`` in process, each robot's controller seeded
    ``seed_of(name)`` (the agent process: ``robot_seed(name)``), every robot with the
    actuator model ``actuator`` (None: the scene's, ideal) and the filter parameters
    ``sets``; the world's summary."""
    scenario = generate(family, seed)
    if actuator is not None:
        scenario = scenario.with_overrides(actuator={"model": actuator})
    scenario, _ = with_controllers(scenario, variant=variant, sets=sets)
    summary = run_local(scenario, seeds={n: seed_of(n) for n in scenario.robot_names()})
    summary["min_clearance"] = min(r["min_clearance"] for r in summary["robots"])
    return summary


CASES = [
    ("swap-8", 1),  # paper: one robot orbits its goal in a hold
    ("doorway", 0),  # paper: orbits a corner of its room in a hold
    ("trap-random", 9),  # paper: stands still in front of an L
    ("trap-random", 10),  # paper: orbits
    ("swap-12", 1),  # paper: bodies overlap; earlier default: a hold begun near the goal
    ("corridor-headon", 1),  # paper and earlier default: both robots turn back, forever
    ("corridor-headon", 0),  # exactly symmetric: solved only by the standstill coin
]


@pytest.mark.parametrize(("family", "seed"), CASES)
def test_the_default_filter_solves_scenes_the_published_one_does_not(family, seed):
    summary = run(family, seed, "ce-cbf")
    assert summary["all_reached_at"] is not None
    assert summary["contacts"] == 0
    assert summary["min_clearance"] >= 0.0


@pytest.mark.parametrize(("family", "seed"), CASES[:2])
def test_the_published_filter_fails_those_scenes(family, seed):
    assert run(family, seed, "ce-cbf-paper")["all_reached_at"] is None


def test_without_their_own_seeds_the_symmetric_corridor_robots_stay_stuck():
    # At the published ell 0.18 m both robots hold and only the coin breaks the tie (at
    # ce-cbf's own 0.14 m the GP leaves them room to pass without one).
    summary = run(
        "corridor-headon", 0, "ce-cbf", seed_of=lambda _name: 1, sets={"gp_length_scale": 0.18}
    )  # the same coin
    assert summary["all_reached_at"] is None


def test_the_default_filter_escapes_the_paper_trap_as_fast_as_the_published_one():
    summary = run("nonconvex-paper", 0, "ce-cbf")
    assert summary["contacts"] == 0
    # published: 28.8-29.2 s; ce-cbf-paper here 30.4 s (the input bounds hold in free space)
    assert summary["all_reached_at"] is not None and summary["all_reached_at"] < 31.0


@pytest.mark.parametrize("seed", [0, 1])
def test_under_the_burger_limits_the_corridor_robots_pass_with_resumed_holds(seed):
    # 3.2 rad/s^2: a re-hold began while the robot still turned the last hold's way;
    # with its own d0 no clear way ended it, and both robots backed into their rooms
    summary = run(
        "corridor-headon", seed, "ce-cbf", actuator="turtlebot3-burger", sets={"resume_time": 1.0}
    )
    assert summary["all_reached_at"] is not None
    assert summary["contacts"] == 0
    assert summary["min_clearance"] >= 0.0


def test_under_the_burger_limits_the_corridor_robots_livelock_at_the_published_length_scale():
    # what the default did before ce-cbf's ell became 0.14 m (docs/filter-history.md):
    # resume_time is off by default, as at 1 s the ideal world loses corridor-headon s1
    # and mixed s0
    summary = run(
        "corridor-headon", 0, "ce-cbf", actuator="turtlebot3-burger",
        sets={"gp_length_scale": 0.18},
    )  # fmt: skip
    assert summary["all_reached_at"] is None


@pytest.mark.parametrize("seed", [0, 1, 2])
def test_under_the_burger_limits_the_default_corridor_robots_pass(seed):
    summary = run("corridor-headon", seed, "ce-cbf", actuator="turtlebot3-burger")
    assert summary["all_reached_at"] is not None
    assert summary["contacts"] == 0
    assert summary["min_clearance"] >= 0.0
