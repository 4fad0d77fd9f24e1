"""Standstill: a robot that has not moved for a while yields or pushes, by a coin of its own.

Two robots in an exactly mirror-symmetric meeting (two robots head-on in a corridor, the
suite's ``corridor-headon`` seed 0) perceive mirror images of each other's situation.
Every rule of the filter is frame-invariant, so they decide alike, for ever: both stop
face to face. Breaking that needs something they do not share. Each robot's filter has
its own seed (:func:`robot_seed`, from the robot's name); when the robot's centre has not
moved ``still_distance`` m for ``still_time`` s away from its goal, it draws a coin: heads
it **yields** for ``yield_time`` s (holds the circulation, which turns it back and away),
tails it **pushes** (no hold: the CBF and the free circulation only, which go on towards
the goal). With probability 1/2 exactly one robot yields; otherwise both stand still
again and draw again. This is the random back-off of shared channels (Ethernet, ALOHA)
applied to a shared passage.

Pure functions on a small immutable state; units m and s. The coin is
``numpy.random.default_rng([seed, draw]).uniform() < 0.5``: deterministic per robot and
draw, so runs repeat exactly.
"""

from __future__ import annotations

import math
import zlib
from typing import NamedTuple

import numpy as np

#: ``StandstillState.mode`` values.
YIELD, PUSH, NONE = 1, -1, 0


class StandstillState(NamedTuple):
    """Where the robot stood still, for how long, and what it is doing about it.

    Attributes:
        x, y: anchor (m): where the robot was when it last moved ``still_distance``.
        still: time (s) spent within ``still_distance`` of the anchor.
        mode: :data:`YIELD`, :data:`PUSH` or :data:`NONE`.
        left: time (s) the mode still lasts.
        draws: coins drawn so far.
    """

    x: float = math.inf
    y: float = math.inf
    still: float = 0.0
    mode: int = NONE
    left: float = 0.0
    draws: int = 0


def robot_seed(name: str) -> int:
    """The filter seed of the robot called ``name`` (CRC-32 of its UTF-8 bytes).

    >>> robot_seed("tb0") == robot_seed("tb0") != robot_seed("tb1")
    True
    """
    return zlib.crc32(name.encode("utf-8"))


def coin(seed: int, draw: int) -> bool:
    """Heads (True) or tails: draw number ``draw`` of the robot seeded ``seed``."""
    return bool(np.random.default_rng([seed, draw]).uniform() < 0.5)


def standstill_step(
    state: StandstillState,
    *,
    x: float,
    y: float,
    goal_distance: float,
    dt: float,
    seed: int,
    still_distance: float,
    still_time: float,
    yield_time: float,
    goal_tolerance: float,
) -> StandstillState:
    """One step: the new state, given the robot centre ``(x, y)`` (m) now.

    A coin is drawn when the robot has been within ``still_distance`` of one spot for
    more than ``still_time`` s, is farther than ``goal_tolerance`` from its goal, and no
    mode is running; the mode then lasts ``yield_time`` s.
    """
    ax, ay, still = state.x, state.y, state.still
    if math.hypot(x - ax, y - ay) > still_distance:
        ax, ay, still = x, y, 0.0
    else:
        still += dt
    mode, left, draws = state.mode, max(0.0, state.left - dt), state.draws
    if left == 0.0:
        mode = NONE
    if still > still_time and left == 0.0 and goal_distance > goal_tolerance:
        draws += 1
        mode = YIELD if coin(seed, draws) else PUSH
        left = yield_time
        still = 0.0
    return StandstillState(ax, ay, still, mode, left, draws)
