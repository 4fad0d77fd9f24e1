"""Is the straight way to the goal free? A test on the raw LiDAR returns.

The body of a robot driving straight from its centre ``a`` to its goal ``b`` sweeps the
capsule of radius ``r`` around the segment ``[a, b]``. If no return lies within
``r + margin`` of that segment, and the whole capsule lies within LiDAR range (so an
obstacle in it would have been seen), nothing the robot can see is in its way: a
circulation hold, whose job is to get round an obstacle in the way, has no purpose.
"""

from __future__ import annotations

import numpy as np


def way_is_clear(
    returns: np.ndarray,
    start: complex,
    goal: complex,
    *,
    clearance: float,
    max_range: float,
    partial: bool = False,
) -> bool:
    """True when no return lies within ``clearance`` (m) of the segment start -> goal.

    Args:
        returns: (M,) complex positions ``x + i y`` (m) of the detected returns, in any
            frame; ``start`` and ``goal`` (m) in the same frame, ``start`` at the scanner.
        clearance: body radius plus margin (m).
        max_range: LiDAR range (m). A capsule reaching beyond it (``|goal - start| +
            clearance > max_range``) may hold unseen obstacles: the answer is then False.

    >>> way_is_clear(np.array([0.3 + 0.3j]), 0j, 0.3 + 0j, clearance=0.15, max_range=0.5)
    True
    >>> way_is_clear(np.array([0.2 + 0.1j]), 0j, 0.3 + 0j, clearance=0.15, max_range=0.5)
    False
    >>> way_is_clear(np.zeros(0, complex), 0j, 0.45 + 0j, clearance=0.15, max_range=0.5)
    False
    """
    seg = goal - start
    length = abs(seg)
    if length + clearance > max_range:
        if not partial:
            return False
        seen = max_range - clearance
        if seen <= 0.0:
            return False
        seg = seg * (seen / length)
        length = seen
    if len(returns) == 0:
        return True
    rel = returns - start
    if length == 0.0:
        return bool(_min(np.abs(rel)) > clearance)
    # Coordinates along the segment (s, in m) and across it (n, in m).
    along = rel * (seg.conjugate() / length)
    # s clipped to [0, length]: np.clip's values, without its ~3 us of Python-level work
    s = _max(along.real, 0.0)
    _lower(s, length, out=s)
    dist = np.abs(along - s)
    return bool(_min(dist) > clearance)


_min = np.minimum.reduce
_max = np.maximum
_lower = np.minimum
