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
    # On (M,) arrays of M ~ 50 returns each NumPy call costs ~0.5-1 us whatever it
    # computes: the steps below are the fewest calls found for these exact numbers.
    if length == 0.0:
        return bool(_min(np.abs(returns - start)) > clearance)
    # Coordinates along the segment (real part, s in m) and across it (imaginary, n in m).
    w = seg.conjugate() / length
    if start:
        along = returns - start
        along *= w
    else:  # the scan taken at the robot's centre (every step of a local run): returns - 0
        # is returns, one call saved
        along = returns * w
    s = along.real
    # s clipped to [0, length]: np.clip's values, without its ~3 us of Python-level work
    clipped = _max(s, _ZERO)
    _lower(clipped, length, out=clipped)
    s -= clipped  # along - clipped: imaginary parts unchanged (n - 0.0 is n)
    return bool(_min(np.abs(along)) > clearance)


_min = np.minimum.reduce
#: 0.0 as a 0-d float64 array: as an ufunc operand ~0.15 us cheaper than a Python float
_ZERO = np.zeros(())
_max = np.maximum
_lower = np.minimum
