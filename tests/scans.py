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
