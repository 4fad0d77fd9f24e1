"""A robot that does not react: non-cooperative traffic for the suite's ``traffic`` family.

:class:`NonReacting` drives the nominal law (docs/algorithm.md section 3: ``u = P (goal -
x)`` of the look-ahead point, capped at ``speed``) straight to its goal and ignores its
LiDAR: it never slows down or turns for anything. It is part of a *scene*, not a
controller under test: ``--variant`` / ``--variants`` leave it in place
(``part_of_scene``; :func:`agents.registry.select`). Select it in a scenario as
``filter = { variant = "agents.traffic:NonReacting", speed = 0.1 }``.

>>> from agents.controller import Observation
>>> c = NonReacting(speed=0.1)
>>> c.reset(seed=0)
>>> round(c.step(Observation.example()).v, 3)
0.1
"""

from __future__ import annotations

import math
from typing import ClassVar

from agents.controller import Command, Observation
from agents.nominal import nominal_input
from agents.unicycle import lookahead_point, si_to_unicycle


class NonReacting:
    """Straight to the goal at up to ``speed`` (m/s), blind to everything around it.

    Args:
        speed: the largest speed of the look-ahead point (m/s), > 0.
        p_gain: P of the nominal law (1/s), > 0.
        lookahead: distance of the look-ahead point ahead of the centre (m), > 0.
    """

    #: never replaced by ``--variant``: it is part of the scene
    part_of_scene: ClassVar[bool] = True

    def __init__(self, *, speed: float = 0.1, p_gain: float = 1.0, lookahead: float = 0.06):
        for name, value in (("speed", speed), ("p_gain", p_gain), ("lookahead", lookahead)):
            if not (isinstance(value, int | float) and math.isfinite(value) and value > 0):
                raise ValueError(f"{name} must be a finite number > 0, got {value!r}")
        self.speed, self.p_gain, self.lookahead = float(speed), float(p_gain), float(lookahead)

    def reset(self, *, seed: int) -> None:
        """Nothing to forget: it has no state."""

    def step(self, obs: Observation) -> Command:
        x, y, theta = obs.pose
        lx, ly = lookahead_point(x, y, theta, self.lookahead)
        ux, uy = nominal_input(
            lx, ly, obs.goal[0], obs.goal[1], p_gain=self.p_gain, speed_limit=self.speed
        )
        v, omega = si_to_unicycle(ux, uy, theta, self.lookahead)
        return Command(v=v, omega=omega, u=(ux, uy), u_nom=(ux, uy), status="non_reacting")
