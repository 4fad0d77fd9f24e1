"""Synthetic LiDAR scans shared by the filter tests."""

from __future__ import annotations

import math

import numpy as np


def wall_ahead(x: float, *, rays: int = 360, max_range: float = 0.5) -> np.ndarray:
    """(rays,) ranges (m) from a scanner at the origin, ray 0 along +x, to the wall at
    ``x`` = const (m) ahead; ``inf`` for the rays that miss it or see it beyond
    ``max_range`` (m)."""
    a = np.arange(rays) * (2 * math.pi / rays)
    c = np.cos(a)
    with np.errstate(divide="ignore"):
        r = np.where(c > 0, x / c, np.inf)
    return np.where(r < max_range, r, np.inf)


def obstacles_scan(
    *,
    segments: tuple[tuple[tuple[float, float], tuple[float, float]], ...] = (),
    discs: tuple[tuple[float, float, float], ...] = (),
    rays: int = 360,
    max_range: float = 0.5,
) -> np.ndarray:
    """(rays,) ranges (m) from a scanner at the origin, ray 0 along +x, to line
    ``segments`` ``((x0, y0), (x1, y1))`` and ``discs`` ``(x, y, radius)`` (m); ``inf``
    where nothing is within ``max_range``."""
    a = np.arange(rays) * (2 * math.pi / rays)
    dx, dy = np.cos(a), np.sin(a)
    best = np.full(rays, np.inf)
    for (x0, y0), (x1, y1) in segments:
        ex, ey = x1 - x0, y1 - y0
        den = dx * -ey + dy * ex  # t d = p0 + s e
        with np.errstate(divide="ignore", invalid="ignore"):
            t = (x0 * -ey + y0 * ex) / den
            s = (x0 * dy - y0 * dx) / -den
        ok = (den != 0) & (t > 0) & (s >= 0) & (s <= 1)
        best = np.where(ok & (t < best), t, best)
    for cx, cy, r in discs:
        b = dx * cx + dy * cy
        disc = b * b - (cx * cx + cy * cy - r * r)
        with np.errstate(invalid="ignore"):
            t = b - np.sqrt(disc)
        ok = (disc >= 0) & (t > 0)
        best = np.where(ok & (t < best), t, best)
    return np.where(best < max_range, best, np.inf)
