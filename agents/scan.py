"""Scan interpretation: which LiDAR rays are returns, and where they hit, in the world frame.

Meaning of a range value ``r`` of ray j (ray j points at ``scan_theta + j 2 pi / rays``
from the scan origin):

- ``0 <= r < max_range``: a return (obstacle point at distance r, m).
- ``r >= max_range``, ``+inf`` or NaN: no return (nothing within range).
- ``r < 0`` (including ``-inf``): an invalid ray; ignored, and counted in the reason.

A scan that cannot be interpreted at all (not a 1-D array of ``rays`` numbers, or every
ray invalid) is *bad*: the filter then commands zero and says why in its record.
"""

from __future__ import annotations

import math
from typing import NamedTuple

import numpy as np


class ScanReading(NamedTuple):
    """What a scan says.

    Attributes:
        ok: False for a scan that cannot be interpreted (then ``reason`` says why).
        rays: (M,) indices of the rays with a return, increasing.
        ranges: (M,) their ranges (m), float64.
        n_invalid: number of invalid (negative) rays ignored.
        reason: "" when all is well; otherwise what was wrong with the scan.
    """

    ok: bool
    rays: np.ndarray
    ranges: np.ndarray
    n_invalid: int
    reason: str


_EMPTY_I = np.zeros(0, dtype=np.intp)
_EMPTY_F = np.zeros(0)

#: The reading of a scan with no return in range and no invalid ray (made once: the
#: commonest reading, away from obstacles, then costs no allocation).
NO_RETURN = ScanReading(True, _EMPTY_I, _EMPTY_F, 0, "")


def read_scan(ranges: object, *, rays: int, max_range: float) -> ScanReading:
    """Interpret raw ranges (any array-like) following the rules of this module."""
    if isinstance(ranges, np.ndarray) and ranges.dtype.kind == "f":
        r = ranges
    else:
        try:
            r = np.asarray(ranges, dtype=np.float64)
        except (TypeError, ValueError) as exc:
            return ScanReading(
                False, _EMPTY_I, _EMPTY_F, 0, f"bad scan: ranges are not numbers ({exc})"
            )
    if r.shape != (rays,):
        return ScanReading(
            False,
            _EMPTY_I,
            _EMPTY_F,
            0,
            f"bad scan: expected {rays} ranges in a 1-D array, got shape {r.shape}",
        )
    idx = (r < max_range).nonzero()[0]  # NaN and +inf compare False: no return
    if len(idx) == 0:  # (negative ranges are among idx)
        return NO_RETURN
    hits = r[idx]
    if len(hits) and _min(hits) < 0.0:  # negative ranges are among the hits
        valid = hits >= 0.0
        n_invalid = len(hits) - int(np.count_nonzero(valid))
        if n_invalid == rays:
            return ScanReading(
                False, _EMPTY_I, _EMPTY_F, n_invalid, "bad scan: every range is negative"
            )
        return ScanReading(
            True,
            idx[valid],
            hits[valid].astype(np.float64),
            n_invalid,
            f"{n_invalid} negative range(s) ignored",
        )
    return ScanReading(True, idx, hits.astype(np.float64), 0, "")


_min = np.minimum.reduce


class RayTable:
    """Precomputed ray directions for a scanner with ``rays`` equally spaced rays."""

    def __init__(self, rays: int) -> None:
        if not isinstance(rays, int) or rays <= 0:
            raise ValueError(f"rays must be a positive integer, got {rays!r}")
        self.rays = rays
        angles = np.arange(rays) * (2.0 * math.pi / rays)
        self.unit = np.exp(1j * angles)  # cos + i sin of each ray's angle offset

    def offsets(self, reading: ScanReading, scan_theta: float) -> np.ndarray:
        """(M, 2) return points relative to the scan origin (m), world orientation."""
        z = self.unit[reading.rays] * (
            reading.ranges * complex(math.cos(scan_theta), math.sin(scan_theta))
        )
        return z.view(np.float64).reshape(-1, 2)
