"""The nominal controller (docs/algorithm.md section 3): straight for the goal, speed-limited."""

from __future__ import annotations

import math

#: The published code scales an over-limit input to this much below the limit (m/s).
NOMINAL_MARGIN = 1e-7


def nominal_input(
    x: float, y: float, goal_x: float, goal_y: float, *, p_gain: float, speed_limit: float
) -> tuple[float, float]:
    """SI input (m/s) ``P (goal - x)`` for the look-ahead point at (x, y) (m).

    If its 2-norm exceeds ``speed_limit`` it is scaled to norm ``speed_limit - 1e-7``.
    """
    ux = p_gain * (goal_x - x)
    uy = p_gain * (goal_y - y)
    norm = math.hypot(ux, uy)
    if norm > speed_limit:
        scale = (speed_limit - NOMINAL_MARGIN) / norm
        ux *= scale
        uy *= scale
    return ux, uy
