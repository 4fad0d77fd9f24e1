"""Plane geometry of segments, shared by scenario files (obstacle distances) and the
LiDAR (ray casting): points and segments in m, segments as rows ``[ax, ay, bx, by]``.

>>> float(segment_distances(np.array([[0.0, 1.0]]), np.array([[-1.0, 0.0, 1.0, 0.0]]))[0, 0])
1.0
"""

from __future__ import annotations

import numpy as np


def segment_terms(segments: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Start points a (S, 2), directions e = b - a (S, 2) and 1 / |e|^2 (S,) of (S, 4) segments."""
    a = segments[:, :2].copy()
    e = segments[:, 2:] - a
    return a, e, 1.0 / np.maximum(e[:, 0] * e[:, 0] + e[:, 1] * e[:, 1], 1e-300)


def point_segment_distances(ap: np.ndarray, e: np.ndarray, inv_l2: np.ndarray) -> np.ndarray:
    """Point-segment distances (m) from ``ap = p - a`` (P, 2), e (P, 2) and 1 / |e|^2 (P,)."""
    t = np.minimum(np.maximum((ap[:, 0] * e[:, 0] + ap[:, 1] * e[:, 1]) * inv_l2, 0.0), 1.0)
    off = ap - t[:, None] * e
    return np.sqrt(off[:, 0] * off[:, 0] + off[:, 1] * off[:, 1])


def segment_distances(points: np.ndarray, segments: np.ndarray) -> np.ndarray:
    """All distances (m) from (R, 2) points to (S, 4) segments ``[ax, ay, bx, by]``; (R, S)."""
    pts = np.asarray(points, dtype=float).reshape(-1, 2)
    segs = np.asarray(segments, dtype=float).reshape(-1, 4)
    r, s = pts.shape[0], segs.shape[0]
    a, e, inv_l2 = segment_terms(segs)
    ap = (pts[:, None, :] - a[None, :, :]).reshape(-1, 2)
    return point_segment_distances(ap, np.tile(e, (r, 1)), np.tile(inv_l2, r)).reshape(r, s)
