"""Which side of the obstacle across the way to the goal the LiDAR sees end.

Mechanism 13 (docs/filter.md), off by default (``hold_edges`` = 0). A hold circulates
round the obstacle the robot meets, with the same sense for every robot (``+pi/2``).
With ``hold_edges`` = 1 the first hold takes the other sense when the scan shows the
obstacle ending on that side only, and running out of range on the other: a door
jamb whose tip is in view, beside a wall that goes on beyond the range. Following the
boundary toward the end in view is the way round that the robot knows of; the other
side is unknown. Measured, it shortens the doorway but loses dense swaps: in a crowd
the run of returns often ends in view on one side only, so neighbours choose
different senses (docs/filter-history.md, "Issue 13: the sense of a hold from the
scan's edges").

The obstacle is the run of neighbouring returns that holds the return nearest in
bearing to the goal; the run goes on from ray to ray while the next ray has a return
no farther than ``gap`` m from this one. A run ends in an *edge* when the next ray has
no return although the surface, extended straight from the run's last two returns,
would cross it within range: the surface stops there. It ends *out of range* when that
extension does not cross the next ray within range (the surface goes on beyond the
LiDAR's reach), and in an edge too where the next return is more than ``gap`` m away
(a gap wide enough to pass).

Units: m, rad. Ray ``j`` points at ``j 2 pi / rays`` in the scan's frame.
"""

from __future__ import annotations

import math

import numpy as np

EDGE, OUT_OF_RANGE, CLOSED = "edge", "out_of_range", "closed"


def _end(
    ranges: np.ndarray, step: float, last: int, before: int, nxt: int, max_range: float
) -> str:
    """How a run that stops after ray ``last`` (``before`` the ray ahead of it in the
    run, or -1 for a one-ray run) ends, with ray ``nxt`` without a return."""
    if before < 0:
        return EDGE  # one ray: a small obstacle seen whole
    a0, a1, a2 = before * step, last * step, nxt * step
    p0 = ranges[before] * np.array([math.cos(a0), math.sin(a0)])
    p1 = ranges[last] * np.array([math.cos(a1), math.sin(a1)])
    d = p1 - p0
    ray = np.array([math.cos(a2), math.sin(a2)])
    # p1 + s d = t ray: the extended surface meets ray nxt at distance t
    den = ray[0] * -d[1] + ray[1] * d[0]
    if abs(den) < 1e-12:
        return OUT_OF_RANGE
    t = (p1[0] * -d[1] + p1[1] * d[0]) / den
    return EDGE if 0.0 < t < max_range else OUT_OF_RANGE


def run_ends(
    rays: np.ndarray,
    ranges: np.ndarray,
    *,
    n_rays: int,
    goal_bearing: float,
    max_range: float,
    gap: float,
) -> tuple[str, str] | None:
    """How the obstacle across the way to the goal ends, clockwise and counterclockwise.

    Args:
        rays: (M,) increasing indices of the rays with a return.
        ranges: (M,) their ranges (m).
        n_rays: rays per revolution.
        goal_bearing: bearing of the goal in the scan's frame (rad).
        max_range: LiDAR range (m).
        gap: returns farther apart than this (m) belong to different obstacles.
    Returns:
        ``(clockwise, counterclockwise)``, each ``"edge"``, ``"out_of_range"`` or
        ``"closed"`` (the run goes all the way round), or None with no return within a
        quarter turn of the goal bearing.

    >>> import numpy as np
    >>> a = np.arange(360) * np.pi / 180
    >>> with np.errstate(divide="ignore"):
    ...     r = np.where(np.cos(a) > 0, 0.3 / np.cos(a), np.inf)  # a wall at x = 0.3 m
    >>> r[(a > 1.0) & (a < 1.6)] = np.inf  # nothing there: the wall is out of range
    >>> r[a > np.pi] = np.inf  # below the x axis the wall stops (a jamb's tip)
    >>> hit = np.flatnonzero(r < 0.5)
    >>> run_ends(hit, r[hit], n_rays=360, goal_bearing=0.2, max_range=0.5, gap=0.3)
    ('edge', 'out_of_range')
    """
    m = len(rays)
    if m == 0:
        return None
    step = 2.0 * math.pi / n_rays
    full = np.full(n_rays, np.inf)
    full[rays] = ranges
    g = goal_bearing / step
    off = (rays - g + n_rays / 2.0) % n_rays - n_rays / 2.0  # signed ray offsets
    k = int(np.argmin(np.abs(off)))
    if abs(off[k]) > n_rays / 4.0:
        return None
    start = int(rays[k])
    ends = []
    for sign in (-1, 1):  # clockwise, then counterclockwise
        j, before, kind = start, -1, CLOSED
        for _ in range(n_rays - 1):
            nxt = (j + sign) % n_rays
            if not math.isfinite(full[nxt]):
                kind = _end(full, step, j, before, nxt, max_range)
                break
            aj, an = j * step, nxt * step
            dist = math.hypot(
                full[nxt] * math.cos(an) - full[j] * math.cos(aj),
                full[nxt] * math.sin(an) - full[j] * math.sin(aj),
            )
            if dist > gap:
                kind = EDGE
                break
            before, j = j, nxt
        ends.append(kind)
    return ends[0], ends[1]


def edge_sense(ends: tuple[str, str] | None) -> int:
    """The circulation sense toward the only end in view: +1 (``theta_cir = +pi/2``,
    round the obstacle's clockwise end) when only that end is an edge, -1 when only the
    counterclockwise end is, 0 (no preference) otherwise.

    >>> edge_sense(("edge", "out_of_range")), edge_sense(("out_of_range", "edge"))
    (1, -1)
    >>> edge_sense(("edge", "edge")), edge_sense(None)
    (0, 0)
    """
    if ends is None:
        return 0
    cw, ccw = ends
    if cw == EDGE and ccw != EDGE:
        return 1
    if ccw == EDGE and cw != EDGE:
        return -1
    return 0
