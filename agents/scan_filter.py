"""LiDAR outlier rejection, applied to the raw ranges before :func:`agents.scan.read_scan`.

A real LiDAR (the Robotarium model of :mod:`world.lidar`: 3 % range noise, 3.5 %
dropout, 1.4 % outliers at a uniformly random range) returns a few *phantom* points
per scan. Each one becomes a GP training point labelled "obstacle"; a phantom a few
centimetres from the robot drives h below zero, the QP becomes infeasible and the
robot drives blind on its previous input. Two rules remove them (docs/filter-history.md has
the measurements):

1. **Nothing is inside the robot.** The scanner sits at the robot centre, so a return
   shorter than the body radius cannot come from an obstacle outside the body: it reads
   as no return.
2. **A surface spans several rays.** Every range is replaced by the median of the
   ``window`` rays centred on it (circular: ray 0 and ray ``rays - 1`` are
   neighbours), a no-return counting as ``max_range``. An isolated phantom (or an
   isolated dropout on a wall) differs from both neighbours and is voted out; a step
   edge between a surface and free space is a fixed point of the median, so surfaces
   keep their extent. What the median erases is a feature narrower than
   ``window // 2 + 1`` rays: with 5 rays of 1 deg, under 2.6 cm across at d_max =
   0.5 m (a robot, 0.2 m wide, spans more than 20 rays at that range).

Negative ranges are invalid rays (see :mod:`agents.scan`); they count as no return in
the medians and stay negative in the output, so the reader still counts them.
"""

from __future__ import annotations

import numpy as np

from agents.scan import NO_RETURN, ScanReading, read_scan

_min = np.fmin.reduce  # ignores NaN

#: Median window (rays) of the default variant ``ce-cbf``.
DEFAULT_WINDOW = 5


def median_filter_scan(
    ranges: object, *, max_range: float, body_radius: float, window: int = DEFAULT_WINDOW
) -> object:
    """The ranges (m) with in-body returns removed and a circular median over ``window`` rays.

    Args:
        ranges: (rays,) raw ranges (m). Anything that is not a 1-D array of floats is
            returned unchanged, for :func:`agents.scan.read_scan` to refuse with its
            own message.
        max_range: d_max (m): no-return value; ranges at or beyond it, +inf and NaN are
            no return.
        body_radius: returns shorter than this (m) lie inside the robot: no return.
        window: odd number of rays of the median (1: no median, only rule 1).
    Returns:
        (rays,) float64 ranges (m): a copy, the input is not modified.
    """
    if window < 1 or window % 2 == 0:
        raise ValueError(f"window must be an odd number of rays >= 1, got {window!r}")
    if not isinstance(ranges, np.ndarray) or ranges.dtype.kind != "f" or ranges.ndim != 1:
        try:
            ranges = np.asarray(ranges, dtype=np.float64)
        except (TypeError, ValueError):
            return ranges
        if ranges.ndim != 1:
            return ranges
    r = ranges.astype(np.float64)  # a copy
    n = len(r)
    # No return (NaN, >= max_range) and in-body returns all read max_range.
    keep = r >= body_radius
    keep &= r < max_range
    clean = np.where(keep, r, max_range)
    if window == 1 or n < window:
        out = clean
    elif window == 5:
        out = _median5_circular(clean)
    else:
        half = window // 2
        idx = (np.arange(n)[:, None] + np.arange(-half, half + 1)[None, :]) % n
        out = np.partition(clean[idx], half, axis=1)[:, half]
    if _min(r) < 0.0:  # NaN-free test: NaN never compares below 0
        invalid = r < 0.0
        out[invalid] = r[invalid]
    return out


def _median5_circular(x: np.ndarray) -> np.ndarray:
    """Circular median of 5 consecutive entries of ``x`` (n >= 5), by a selection network."""
    n = len(x)
    p = np.concatenate((x[-2:], x, x[:2]))  # circular padding: p[k + 2] = x[k]
    a, b, c, d, e = p[0:n], p[1 : n + 1], x, p[3 : n + 3], p[4 : n + 4]
    mn, mx = np.minimum, np.maximum
    # f, g are the middle two of (a, b, c, d): each pair's smaller / larger one
    # excludes the smallest / largest of the four. The median of five is then the
    # median of (the middle two, e).
    f = mx(mn(a, b), mn(c, d))
    g = mn(mx(a, b), mx(c, d))
    return _median_of_3(mn(f, g), mx(f, g), e)


def _median_of_3(lo: np.ndarray, hi: np.ndarray, e: np.ndarray) -> np.ndarray:
    """Median of (lo, hi, e) given lo <= hi element-wise."""
    return np.minimum(np.maximum(lo, e), hi)


class FilteredScanReader:
    """:func:`median_filter_scan` then :func:`agents.scan.read_scan`, fused and buffered.

    ``reader(ranges)`` is the same :class:`agents.scan.ScanReading` as
    ``read_scan(median_filter_scan(ranges, ...), rays=rays, max_range=max_range)``, bit
    for bit, in about a third of the time (a 360-ray scan, 5-ray window): a scan of
    ``rays`` floats with no negative, in-body or -inf range is cleaned and filtered in
    buffers allocated once, with the median's pair minima and maxima shared by
    neighbouring windows, and read without a second pass; a scan with nothing in range
    is read without a median. Anything else (other windows, in-body or invalid returns,
    malformed scans) goes through the two functions themselves.

    Args:
        rays: number of rays of the scans to read.
        max_range, body_radius, window: as :func:`median_filter_scan` (m, m, rays).
    """

    def __init__(
        self, rays: int, *, max_range: float, body_radius: float, window: int = DEFAULT_WINDOW
    ) -> None:
        if window < 1 or window % 2 == 0:
            raise ValueError(f"window must be an odd number of rays >= 1, got {window!r}")
        self.rays = int(rays)
        self.max_range = float(max_range)
        # d_max as a 0-d float64 array for the ufuncs of every scan: a Python float operand
        # costs each call ~0.15 us of scalar conversion; the values are the same
        self._max_range = np.array(self.max_range)
        self.body_radius = float(body_radius)
        self.window = int(window)
        self._fast = self.window == 5 and self.rays >= 5
        n = self.rays
        pad = np.zeros(n + 4)  # circular padding: pad[k + 2] = clean[k]
        pair_lo, pair_hi = np.zeros(n + 3), np.zeros(n + 3)
        self._out, self._hi = np.zeros(n), np.zeros(n)
        self._mask = np.zeros(n, dtype=bool)
        self._pad = pad
        # views made once: slicing costs as much as the arithmetic on 360 floats
        self._clean = pad[2 : n + 2]
        self._wrap = (pad[0:2], pad[n : n + 2], pad[n + 2 : n + 4], pad[2:4])
        self._pairs = (pad[: n + 3], pad[1 : n + 4], pair_lo, pair_hi)
        self._quads = (pair_lo[0:n], pair_lo[2 : n + 2], pair_hi[0:n], pair_hi[2 : n + 2])
        self._last = pad[4 : n + 4]

    def __call__(self, ranges: object) -> ScanReading:
        """The reading of the filtered scan (see the class docstring)."""
        if (
            not self._fast
            or not isinstance(ranges, np.ndarray)
            or ranges.dtype.kind != "f"
            or ranges.shape != (self.rays,)
        ):
            return self._slow(ranges)
        low = float(_min(ranges))  # NaN (no return) ignored; NaN only if every ray is NaN
        if not low >= self.body_radius:  # in-body or negative returns, or all NaN
            return self._slow(ranges)
        if low >= self.max_range:  # nothing in range: every median is max_range
            return NO_RETURN
        mn, mx = np.minimum, np.maximum
        clean = self._clean
        np.fmin(ranges, self._max_range, out=clean, dtype=np.float64)  # no return -> max_range
        head, tail_src, tail, head_src = self._wrap
        head[...] = tail_src
        tail[...] = head_src
        a, b, lo, hi = self._pairs
        mn(a, b, out=lo)  # lo[k] = min(pad[k], pad[k + 1]), shared by windows k and k - 2
        mx(a, b, out=hi)
        lo_ab, lo_cd, hi_ab, hi_cd = self._quads
        out, g = self._out, self._hi
        # window k is pad[k .. k + 4] = (a, b, c, d, e): f, g the middle two of (a, b, c,
        # d) as in _median5_circular, then the median of (min(f, g), max(f, g), e)
        f = mx(lo_ab, lo_cd, out=out)
        mn(hi_ab, hi_cd, out=g)
        lo3 = mn(f, g)
        mx(f, g, out=g)
        mx(lo3, self._last, out=lo3)
        mn(lo3, g, out=lo3)
        mask = np.less(lo3, self._max_range, out=self._mask)
        idx = mask.nonzero()[0]
        return ScanReading(True, idx, lo3.take(idx), 0, "")

    def _slow(self, ranges: object) -> ScanReading:
        filtered = median_filter_scan(
            ranges, max_range=self.max_range, body_radius=self.body_radius, window=self.window
        )
        return read_scan(filtered, rays=self.rays, max_range=self.max_range)
