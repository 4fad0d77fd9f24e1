"""Circulation: coefficient k_cir, status bound k_sts, direction u_cir, and the hold rule.

docs/algorithm.md sections 6 and 7. Pure functions on plain floats (units: m, m/s, rad).
"""

from __future__ import annotations

import math
from typing import NamedTuple

#: Vectors shorter than this are scaled up (exactly, by a power of two) before being
#: normalised: dividing subnormal components by their subnormal norm is inexact.
_TINY = 2.0**-500
_SCALE = 2.0**600


def _unit(x: float, y: float) -> tuple[float, float] | None:
    """``(x, y) / |(x, y)|``, accurate down to subnormal components; None for (0, 0)."""
    n = math.hypot(x, y)
    if n == 0.0:
        return None
    if n < _TINY:
        x *= _SCALE
        y *= _SCALE
        n = math.hypot(x, y)
    return x / n, y / n


def circulation_coefficient(
    unom_x: float,
    unom_y: float,
    grad_x: float,
    grad_y: float,
    h: float,
    *,
    a: float,
    h_c0: float,
    b: float,
) -> float:
    """k_cir in [-1, 1]: how much the nominal input pushes into the obstacle, near it.

    ``cos psi = (u_nom/|u_nom|) . (-grad_h/|grad_h|)`` (0 if either vector is zero) and
    ``k_cir = 2 / (1 + exp(-a (cos psi / max(h, b) - 1/h_c0))) - 1``, evaluated as the
    identical but overflow-free ``tanh(a (cos psi / max(h, b) - 1/h_c0) / 2)``.
    """
    u = _unit(unom_x, unom_y)
    g = _unit(grad_x, grad_y)
    cos_psi = 0.0 if u is None or g is None else -(u[0] * g[0] + u[1] * g[1])
    z = a * (cos_psi / max(h, b) - 1.0 / h_c0)
    return math.tanh(0.5 * z)


def status_bound(k_cir: float, *, k_abs: float, speed_limit: float) -> float:
    """k_sts (m/s): maps k_cir = -1 to -u_m (row inactive) and k_cir = 1 to k_abs (forced)."""
    return 0.5 * ((k_abs - speed_limit) + (k_abs + speed_limit) * k_cir)


def circulation_direction(
    grad_x: float, grad_y: float, theta_cir: float = math.pi / 2.0
) -> tuple[float, float]:
    """Unit circulation direction ``R(theta_cir) grad_h/|grad_h|``; (0, 0) if grad_h = 0.

    ``theta_cir = +pi/2`` (the published code's fixed choice) gives ``(-g_y, g_x)/|g|``
    exactly, without trigonometric rounding.
    """
    g = _unit(grad_x, grad_y)
    if g is None:
        return 0.0, 0.0
    gx, gy = g
    if theta_cir == math.pi / 2.0:
        return -gy, gx
    if theta_cir == -math.pi / 2.0:
        return gy, -gx
    c, s = math.cos(theta_cir), math.sin(theta_cir)
    return c * gx - s * gy, s * gx + c * gy


class HoldState(NamedTuple):
    """Hold state of one robot: ``hold`` and the goal distance ``d0`` (m) where it began."""

    hold: bool = False
    d0: float = math.nan


def release_hold(state: HoldState, goal_distance: float, *, hold_release: float) -> HoldState:
    """Step 1 of section 5: end the hold once ``d < d0 - eps_d`` (distances in m)."""
    if state.hold and goal_distance < state.d0 - hold_release:
        return HoldState(False, state.d0)
    return state


def start_hold(
    state: HoldState, k_cir: float, goal_distance: float, *, hold_threshold: float
) -> HoldState:
    """Step 3 of section 5: begin a hold (remembering d0 = d) when k_cir > 1 - eps_c."""
    if not state.hold and k_cir > hold_threshold:
        return HoldState(True, goal_distance)
    return state
