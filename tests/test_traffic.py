"""agents/traffic.py: a non-reacting robot drives straight to its goal, blind."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest

from agents import registry
from agents.controller import Observation
from agents.traffic import NonReacting


def test_it_drives_at_its_speed_straight_into_what_is_ahead():
    ranges = np.full(360, np.inf, dtype=np.float32)
    ranges[:10] = ranges[-10:] = 0.12  # a wall just ahead
    obs = dataclasses.replace(Observation.example(), goal=(3.0, 0.0), ranges=ranges)
    cmd = NonReacting(speed=0.1).step(obs)
    assert cmd.v == pytest.approx(0.1, abs=1e-6) and cmd.omega == pytest.approx(0.0)
    assert cmd.status == "non_reacting"


def test_it_turns_towards_a_goal_to_its_side():
    obs = dataclasses.replace(Observation.example(), goal=(0.0, 2.0))
    assert NonReacting().step(obs).omega > 0


def test_it_is_part_of_the_scene_and_refuses_a_bad_speed():
    assert registry.resolve("agents.traffic:NonReacting").factory.part_of_scene
    tables = {"a": {"variant": "agents.traffic:NonReacting", "speed": 0.05}}
    assert registry.select(tables, variant="ce-cbf", sets={"k_abs": 0.1})[0] == tables
    with pytest.raises(ValueError, match="speed must be"):
        NonReacting(speed=0.0)
