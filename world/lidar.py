"""Vectorised 2-D LiDAR: exact ray casting against segments and circles.

Ray ``j`` of a robot at ``(x, y)`` with heading ``theta`` leaves the robot
centre at angle ``theta + j * 2 pi / rays``; its reading is the distance (m) to
the first segment or circle boundary it crosses at distance >= 0, or exactly
``max_range`` when there is none within range.

Cost does not grow with the size of the map: a :class:`SegmentGrid` (uniform
grid, built once for the static walls) hands each origin only the walls within
``max_range`` of it, and circles are culled by distance. All surviving
(origin, candidate) pairs are then intersected with all rays in one numpy batch.

:func:`apply_faults` turns exact scans into faulty ones (relative range noise,
dropped returns, random outliers), vectorised over all rays of all robots.
"""

from __future__ import annotations

import math

import numpy as np

from schemas.geometry import point_segment_distances as _distances
from schemas.geometry import segment_distances
from schemas.geometry import segment_terms as _segment_terms

__all__ = [
    "SegmentGrid",
    "apply_faults",
    "cast",
    "cast_pairs",
    "min_per_row",
    "near_circles",
    "near_segments",
    "ray_directions",
]


def ray_directions(rays: int) -> tuple[np.ndarray, np.ndarray]:
    """Cosines and sines of the ray angles ``j * 2 pi / rays`` in the robot frame, each (rays,)."""
    angles = np.arange(rays) * (2.0 * math.pi / rays)
    return np.cos(angles), np.sin(angles)


class SegmentGrid:
    """Uniform grid over fixed wall segments, answering "which walls are near these points".

    Each cell lists every segment that may come within ``radius`` of a point in
    the cell (a superset; :meth:`near` filters exactly). Points outside the grid
    use the nearest border cell, which is still exact because every segment lies
    inside the grid.

    Args:
        segments: (S, 4) rows ``[ax, ay, bx, by]`` (m).
        radius: largest query radius (m) the grid serves, e.g. the LiDAR range.
        cell: cell side (m); default ``radius / 2``.
    """

    def __init__(self, segments: np.ndarray, *, radius: float, cell: float | None = None) -> None:
        segs = np.asarray(segments, dtype=float).reshape(-1, 4)
        if radius <= 0:
            raise ValueError(f"radius must be > 0 m, got {radius}")
        self.segments = segs
        self._a, self._e, self._inv_l2 = _segment_terms(segs)
        self.radius = float(radius)
        self.cell = float(cell) if cell is not None else self.radius / 2.0
        if segs.shape[0] == 0:
            self.origin = np.zeros(2)
            self.shape = (1, 1)
            self.table = np.full((1, 1), -1, dtype=np.intp)
            return
        lo = np.minimum(segs[:, :2], segs[:, 2:]).min(axis=0)
        hi = np.maximum(segs[:, :2], segs[:, 2:]).max(axis=0)
        self.origin = lo
        nx, ny = (np.floor((hi - lo) / self.cell).astype(int) + 1).tolist()
        self.shape = (nx, ny)
        reach = self.radius + self.cell * math.sqrt(0.5)  # radius + half the cell diagonal
        cells: list[list[int]] = [[] for _ in range(nx * ny)]
        for s, seg in enumerate(segs):
            a, b = seg[:2], seg[2:]
            c0 = np.floor((np.minimum(a, b) - reach - lo) / self.cell).astype(int)
            c1 = np.floor((np.maximum(a, b) + reach - lo) / self.cell).astype(int)
            c0 = np.maximum(c0, 0)
            c1 = np.minimum(c1, [nx - 1, ny - 1])
            ix, iy = np.meshgrid(
                np.arange(c0[0], c1[0] + 1), np.arange(c0[1], c1[1] + 1), indexing="ij"
            )
            ix, iy = ix.ravel(), iy.ravel()
            centres = lo + (np.stack([ix, iy], axis=1) + 0.5) * self.cell
            near = segment_distances(centres, seg[None, :])[:, 0] <= reach
            for k in (ix[near] * ny + iy[near]).tolist():
                cells[k].append(s)
        width = max(1, max(len(c) for c in cells))
        table = np.full((nx * ny, width), -1, dtype=np.intp)
        for k, c in enumerate(cells):
            table[k, : len(c)] = c
        self.table = table

    def near(
        self, points: np.ndarray, radius: float | None = None
    ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Pairs ``(point index, segment index)`` with the segment within ``radius`` (m).

        Args:
            points: (R, 2) query points (m).
            radius: at most the grid's radius; default the grid's radius.

        Returns:
            ``(pi, si, dist)``: (P,) point indices (sorted), (P,) segment indices,
            (P,) point-to-segment distances (m).
        """
        r = self.radius if radius is None else float(radius)
        if r > self.radius * (1 + 1e-12):
            raise ValueError(f"query radius {r} m exceeds the grid's {self.radius} m; rebuild it")
        pts = np.asarray(points, dtype=float).reshape(-1, 2)
        if self.segments.shape[0] == 0 or pts.shape[0] == 0:
            empty = np.empty(0, dtype=np.intp)
            return empty, empty, np.empty(0)
        nx, ny = self.shape
        c = ((pts - self.origin) * (1.0 / self.cell)).astype(np.intp)  # floor for >= 0
        c = np.minimum(np.maximum(c, 0), (nx - 1, ny - 1))
        cand = self.table[c[:, 0] * ny + c[:, 1]]  # (R, W)
        pi, slot = np.nonzero(cand >= 0)
        si = cand[pi, slot]
        d = _distances(pts[pi] - self._a[si], self._e[si], self._inv_l2[si])
        keep = d <= r
        return pi[keep], si[keep], d[keep]


def near_segments(
    points: np.ndarray, segments: np.ndarray | SegmentGrid, radius: float
) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """Pairs ``(point index, segment index)`` within ``radius`` (m), and the segment rows.

    ``segments`` is either a prebuilt :class:`SegmentGrid` or a plain (S, 4)
    array (checked against every point: fine for small maps).

    Returns:
        ``(pi, si, dist, rows)``: (P,) point indices (sorted), (P,) segment
        indices, (P,) distances (m), and the (S, 4) array the indices refer to.
    """
    if isinstance(segments, SegmentGrid):
        return (*segments.near(points, radius), segments.segments)
    segs = np.asarray(segments, dtype=float).reshape(-1, 4)
    pts = np.asarray(points, dtype=float).reshape(-1, 2)
    if segs.shape[0] == 0 or pts.shape[0] == 0:
        empty = np.empty(0, dtype=np.intp)
        return empty, empty, np.empty(0), segs
    dist = segment_distances(pts, segs)
    pi, si = np.nonzero(dist <= radius)
    return pi, si, dist[pi, si], segs


def near_circles(
    points: np.ndarray,
    circles: np.ndarray,
    radius: float,
    skip: np.ndarray | None = None,
) -> tuple[np.ndarray, np.ndarray]:
    """Pairs ``(point index, circle index)`` whose circle boundary comes within ``radius``.

    Args:
        points: (R, 2) query points (m).
        circles: (C, 3) rows ``[cx, cy, r]`` (m).
        radius: query radius (m).
        skip: (R,) circle index each point ignores (its own body), or -1.

    Returns:
        Two (P,) integer arrays, sorted by point index.
    """
    pts = np.asarray(points, dtype=float).reshape(-1, 2)
    circ = np.asarray(circles, dtype=float).reshape(-1, 3)
    if circ.shape[0] == 0 or pts.shape[0] == 0:
        empty = np.empty(0, dtype=np.intp)
        return empty, empty
    dx = pts[:, 0:1] - circ[None, :, 0]
    dy = pts[:, 1:2] - circ[None, :, 1]
    # Boundary within radius: the circle's nearest rim point is at |d - r| <= radius.
    close = np.abs(np.sqrt(dx * dx + dy * dy) - circ[None, :, 2]) <= radius
    if skip is not None:
        skip = np.asarray(skip, dtype=np.intp)
        own = skip >= 0
        close[np.nonzero(own)[0], skip[own]] = False
    pi, ci = np.nonzero(close)
    return pi, ci


def cast(
    origins: np.ndarray,
    headings: np.ndarray,
    *,
    rays: int,
    max_range: float,
    segments: np.ndarray | SegmentGrid,
    circles: np.ndarray,
    skip_circle: np.ndarray | None = None,
) -> np.ndarray:
    """Range readings of ``R`` LiDARs at once.

    Args:
        origins: (R, 2) ray origins, the robot centres (m).
        headings: (R,) headings (rad); ray j is at ``heading + j * 2 pi / rays``.
        rays: rays per scan.
        max_range: maximum range (m); rays with no return read exactly this.
        segments: (S, 4) walls ``[ax, ay, bx, by]`` (m), or a :class:`SegmentGrid`
            over them (faster for large maps; its radius must be >= max_range).
        circles: (C, 3) discs ``[cx, cy, r]`` (m): static discs and robot bodies.
        skip_circle: (R,) index into ``circles`` of each origin's own body, or -1.

    Returns:
        (R, rays) float32 ranges (m) in ``[0, max_range]``.
    """
    o = np.asarray(origins, dtype=float).reshape(-1, 2)
    circ = np.asarray(circles, dtype=float).reshape(-1, 3)
    pi, si, _, segs = near_segments(o, segments, max_range)
    cp, ci = near_circles(o, circ, max_range, skip_circle)
    return cast_pairs(
        o,
        headings,
        rays=rays,
        max_range=max_range,
        segment_origin=pi,
        segments=segs[si],
        circle_origin=cp,
        circles=circ[ci],
    )


def cast_pairs(
    origins: np.ndarray,
    headings: np.ndarray,
    *,
    rays: int,
    max_range: float,
    segment_origin: np.ndarray,
    segments: np.ndarray,
    circle_origin: np.ndarray,
    circles: np.ndarray,
) -> np.ndarray:
    """Like :func:`cast`, with the candidates already picked (no culling here).

    Args:
        origins: (R, 2) ray origins (m); headings: (R,) (rad).
        segment_origin: (P,) origin index of each candidate segment.
        segments: (P, 4) the candidate segments ``[ax, ay, bx, by]`` (m).
        circle_origin: (Q,) origin index of each candidate circle.
        circles: (Q, 3) the candidate circles ``[cx, cy, r]`` (m).

    Returns:
        (R, rays) float32 ranges (m) in ``[0, max_range]``.

    Long on purpose: one vectorised pass over every (robot, candidate) pair; split, its arrays would
    be handed between functions.
    """
    o = np.asarray(origins, dtype=float).reshape(-1, 2)
    th = np.asarray(headings, dtype=float).reshape(-1)
    n = o.shape[0]
    out = np.full(n * rays, max_range, dtype=float)
    p, q = len(segment_origin), len(circle_origin)
    if p + q == 0:
        return out.reshape(n, rays).astype(np.float32)
    cos_j, sin_j = ray_directions(rays)
    # Every point involved (segment ends a and b, circle centres) relative to its origin,
    # rotated into the origin's frame, where ray j is at angle j * 2 pi / rays.
    owner = np.concatenate([segment_origin, segment_origin, circle_origin])
    rel = np.concatenate([segments[:, :2], segments[:, 2:], circles[:, :2]]) - o[owner]
    c, s = np.cos(th)[owner], np.sin(th)[owner]
    lx = c * rel[:, 0] + s * rel[:, 1]
    ly = c * rel[:, 1] - s * rel[:, 0]
    angle = np.arctan2(ly, lx)
    # Angular window of each candidate: between a segment's ends (< pi), or a circle's
    # centre +- its half-width (everything when the origin is inside it).
    sweep = (angle[p : 2 * p] - angle[:p] + math.pi) % (2 * math.pi) - math.pi
    cx, cy, rho = lx[2 * p :], ly[2 * p :], circles[:, 2]
    d2 = cx * cx + cy * cy
    outside = d2 > rho * rho
    half = np.where(
        outside, np.arcsin(np.minimum(rho / np.sqrt(np.maximum(d2, 1e-300)), 1.0)), math.pi
    )
    start = np.concatenate(
        [np.where(sweep >= 0, angle[:p], angle[p : 2 * p]), angle[2 * p :] - half]
    )
    span = np.concatenate([np.abs(sweep), 2 * half])
    item, j, split = _ray_windows(start, span, rays, first=p)
    cj, sj = cos_j[j], sin_j[j]
    t = np.empty(len(j))

    if p:  # ray t*d meets a + u*e: t = (a x e)/(d x e), u = (a x d)/(d x e)
        k = item[:split]
        ax, ay = lx[:p], ly[:p]
        ex, ey = lx[p : 2 * p] - ax, ly[p : 2 * p] - ay
        a_cross_e = (ax * ey - ay * ex)[k]
        px, py, qx, qy = ax[k], ay[k], ex[k], ey[k]
        dc, ds = cj[:split], sj[:split]
        with np.errstate(divide="ignore", invalid="ignore"):
            inv = 1.0 / (dc * qy - ds * qx)
            ts = a_cross_e * inv
            u = (px * ds - py * dc) * inv
        ts[~((ts >= 0) & (u >= 0) & (u <= 1))] = np.inf
        t[:split] = ts

    if q:  # |t d - c| = rho: t = b -+ sqrt(b^2 - (|c|^2 - rho^2)), b = d . c
        k = item[split:] - p
        b = cj[split:] * cx[k] + sj[split:] * cy[k]
        qk = (d2 - rho * rho)[k]
        disc = b * b - qk
        root = np.sqrt(np.maximum(disc, 0.0))
        # From outside: the near crossing, if ahead. From inside: the far crossing.
        tc = np.where(outside[k], b - root, b + root)
        tc[~((disc >= 0) & (tc >= 0))] = np.inf
        t[split:] = tc

    np.minimum.at(out, owner[np.concatenate([item[:split], item[split:] + p])] * rays + j, t)
    np.minimum(out, max_range, out=out)
    return out.reshape(n, rays).astype(np.float32)


def _ray_windows(
    start: np.ndarray, span: np.ndarray, rays: int, *, first: int = 0
) -> tuple[np.ndarray, np.ndarray, int]:
    """Rays whose angle ``j * 2 pi / rays`` may fall in ``[start, start + span]`` (rad), per item.

    Returns ``(item, j, split)``: flat (E,) arrays listing every (item, ray) pair in item
    order, and the number of pairs belonging to the ``first`` items. One ray of margin on
    each side, never more than ``rays`` rays per item.
    """
    step = 2 * math.pi / rays
    j0 = np.floor((start - 1e-9) * (1 / step)).astype(np.intp)
    count = np.minimum((span * (1 / step) + 2e-9 / step).astype(np.intp) + 2, rays)
    ends = np.cumsum(count)
    item = np.repeat(np.arange(count.size), count)
    j = (np.repeat(j0 - (ends - count), count) + np.arange(item.size)) % rays
    return item, j, int(ends[first - 1]) if first else 0


def min_per_row(out: np.ndarray, rows: np.ndarray, values: np.ndarray) -> None:
    """In place ``out[rows[k]] = min(out[rows[k]], values[k])``; ``rows`` (P,) sorted, non-empty.

    ``out`` is (R,) and ``values`` (P,), or (R, W) and (P, W).
    """
    starts = np.flatnonzero(np.r_[True, rows[1:] != rows[:-1]])
    per_row = np.minimum.reduceat(values, starts, axis=0)
    which = rows[starts]
    out[which] = np.minimum(out[which], per_row)


def apply_faults(
    ranges: np.ndarray,
    *,
    max_range: float,
    noise: float = 0.0,
    dropout: float = 0.0,
    outliers: float = 0.0,
    rng: np.random.Generator,
) -> np.ndarray:
    """Sensor faults applied to exact ranges, independently per ray, in this order.

    1. Noise: a return at true range ``r`` (``r < max_range``) reads ``r (1 + e)``,
       ``e ~ Normal(0, noise)``, clipped to ``[0, max_range)`` (it stays a return).
    2. Dropout: each return, with probability ``dropout``, reads exactly
       ``max_range`` (no return).
    3. Outliers: every ray, return or not, with probability ``outliers``, reads a
       range drawn uniformly from ``[0, max_range)``.

    Only the draws a nonzero rate needs are taken from ``rng``; with all rates 0
    the input is returned unchanged (the same array, no draws).

    Args:
        ranges: (R, rays) float32 exact ranges (m) in ``[0, max_range]``, as from :func:`cast`.
        max_range: the LiDAR range (m); ``float32(max_range)`` marks "no return".
        noise: relative standard deviation of a return (dimensionless, >= 0).
        dropout: probability in [0, 1] that a return is lost.
        outliers: probability in [0, 1] that a ray reads a random range.
        rng: source of the draws.

    Returns:
        (R, rays) float32 ranges (m) in ``[0, max_range]``.
    """
    if noise == 0 and dropout == 0 and outliers == 0:
        return ranges
    out = np.array(ranges, dtype=np.float32)
    top = np.float32(max_range)
    below = np.nextafter(top, np.float32(0.0))  # the largest reading that is still a return
    hit = out < top
    shape = out.shape
    if noise > 0:  # float32 throughout: half the cost, and 1e-7 relative is plenty
        noisy = rng.standard_normal(shape, dtype=np.float32)
        noisy *= np.float32(noise)
        noisy += np.float32(1.0)
        noisy *= out
        np.maximum(noisy, np.float32(0.0), out=noisy)
        np.minimum(noisy, below, out=noisy)
        np.copyto(out, noisy, where=hit)
    if dropout > 0:
        out[hit & (rng.random(shape, dtype=np.float32) < dropout)] = top
    if outliers > 0:
        wild = rng.random(shape, dtype=np.float32) < outliers
        k = int(np.count_nonzero(wild))
        if k:
            values = rng.random(k, dtype=np.float32)
            values *= top
            out[wild] = np.minimum(values, below)
    return out
