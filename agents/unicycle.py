"""The single-integrator (SI) <-> unicycle map at the look-ahead point (docs/algorithm.md 1).

The filter works on the SI model ``x_dot = u`` of the look-ahead point
``x = p + l [cos theta, sin theta]``; a unicycle ``(v, omega)`` moves that point
exactly with ``u``. All functions take and return plain floats.
"""

from __future__ import annotations

import math


def lookahead_point(x: float, y: float, theta: float, lookahead: float) -> tuple[float, float]:
    """Look-ahead point (m) of a robot at centre (x, y) (m) with heading theta (rad)."""
    return x + lookahead * math.cos(theta), y + lookahead * math.sin(theta)


def si_to_unicycle(ux: float, uy: float, theta: float, lookahead: float) -> tuple[float, float]:
    """Unicycle command ``(v [m/s], omega [rad/s])`` that moves the look-ahead point at u (m/s).

    ``v = u_x cos theta + u_y sin theta``, ``omega = (-u_x sin theta + u_y cos theta) / l``.
    """
    c, s = math.cos(theta), math.sin(theta)
    return ux * c + uy * s, (-ux * s + uy * c) / lookahead


def unicycle_to_si(v: float, omega: float, theta: float, lookahead: float) -> tuple[float, float]:
    """Velocity (m/s) of the look-ahead point under the unicycle command (v, omega).

    Inverse of :func:`si_to_unicycle`: ``u = v [cos, sin] + l omega [-sin, cos]``.
    """
    c, s = math.cos(theta), math.sin(theta)
    w = lookahead * omega
    return v * c - w * s, v * s + w * c
