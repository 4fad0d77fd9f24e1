"""LiDAR Gaussian-process safety function h(x) (ALGORITHM.md section 3).

Pure functions: greedy thinning of the detected points, the GP fit (``beta``),
and h / grad h at query points. Lengths in m; h is dimensionless (it behaves
like a distance near obstacles, 1 - r far from them).

GP model: squared-exponential kernel ``k(a, b) = sigma_f^2 exp(-|a-b|^2 / (2 ell^2))``,
prior mean 1, every kept point labelled -1 (target -2 about the mean), noise
``sigma_y^2`` on the training diagonal only; ``beta = K^-1 Y`` and
``h(x) = k(x, X) beta + 1 - r``.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

#: GP training target of every kept point, about the prior mean 1 (label -1).
TARGET = -2.0


def pairwise_sq_distances(points: np.ndarray) -> np.ndarray:
    """Squared distances (m^2), shape (M, M), between the rows of ``points`` (M, 2).

    Uses the Gram identity ``|a|^2 + |b|^2 - 2 a.b`` (one BLAS call); rounding is
    ~1e-16 m^2 for points within a metre of the origin, so pass coordinates
    relative to a nearby origin (e.g. the scan origin).
    """
    sq = np.einsum("ij,ij->i", points, points)
    d2 = points @ points.T
    d2 *= -2.0
    d2 += sq[:, None]
    d2 += sq[None, :]
    return d2


def thin_indices(sq_dist: np.ndarray, min_distance: float) -> list[int]:
    """Greedy thinning in row order: indices of the points kept.

    A point is kept iff it is farther than ``min_distance`` (m) from every point
    kept before it. Equivalent form used here: keep the first remaining point,
    drop every remaining point within ``min_distance`` of it, repeat; so the
    work is one pass per *kept* point, on bit masks.

    Args:
        sq_dist: (M, M) squared distances (m^2), e.g. from :func:`pairwise_sq_distances`.
        min_distance: d_min (m); 0 keeps every point except exact duplicates.
    """
    m = sq_dist.shape[0]
    if m == 0:
        return []
    near = sq_dist <= min_distance * min_distance
    packed = np.packbits(near, axis=1, bitorder="little")
    row_bytes = packed.shape[1]
    buf = packed.tobytes()
    alive = (1 << m) - 1
    kept: list[int] = []
    from_bytes = int.from_bytes
    while alive:
        i = (alive & -alive).bit_length() - 1
        kept.append(i)
        start = i * row_bytes
        alive &= ~from_bytes(buf[start : start + row_bytes], "little")
        alive &= ~(1 << i)
    return kept


def thin_points(points: np.ndarray, min_distance: float) -> np.ndarray:
    """The kept rows of ``points`` (M, 2) after greedy thinning (see :func:`thin_indices`)."""
    points = np.asarray(points, dtype=float).reshape(-1, 2)
    if len(points) == 0:
        return points.copy()
    origin = points[0]
    idx = thin_indices(pairwise_sq_distances(points - origin), min_distance)
    return points[idx]


@dataclass(frozen=True)
class GpSafety:
    """A fitted GP safety function.

    Attributes:
        points: (N, 2) training points X (m), world frame.
        beta: (N,) weights ``K^-1 Y``.
        length_scale: ell (m).
        sigma_f: kernel amplitude.
        robot_radius: r (m), subtracted from the GP mean.
    """

    points: np.ndarray
    beta: np.ndarray
    length_scale: float
    sigma_f: float
    robot_radius: float

    def h(self, queries: np.ndarray) -> np.ndarray:
        """h at query points (M, 2) (m) -> (M,). With no training point h = 1."""
        return evaluate(
            self.points,
            self.beta,
            queries,
            length_scale=self.length_scale,
            sigma_f=self.sigma_f,
            robot_radius=self.robot_radius,
        )

    def value_and_grad(self, x: float, y: float) -> tuple[float, float, float]:
        """``(h, dh/dx, dh/dy)`` at one point (x, y) (m); the gradient is per m.

        With no training point: ``(1.0, 0.0, 0.0)`` (no constraint from the map).
        """
        return value_and_grad(
            self.points,
            self.beta,
            x,
            y,
            length_scale=self.length_scale,
            sigma_f=self.sigma_f,
            robot_radius=self.robot_radius,
        )


def fit_weights(
    sq_dist: np.ndarray, *, length_scale: float, sigma_f: float, sigma_y: float
) -> np.ndarray:
    """``beta = (k(X, X) + sigma_y^2 I)^-1 Y`` from the (N, N) squared distances (m^2) -> (N,)."""
    n = sq_dist.shape[0]
    if n == 0:
        return np.zeros(0)
    k = np.exp(sq_dist * (-0.5 / (length_scale * length_scale)))
    if sigma_f != 1.0:
        k *= sigma_f * sigma_f
    k.flat[:: n + 1] += sigma_y * sigma_y
    return np.linalg.solve(k, np.full(n, TARGET))


def fit(
    points: np.ndarray,
    *,
    length_scale: float,
    sigma_f: float = 1.0,
    sigma_y: float = 0.01,
    robot_radius: float = 0.1,
) -> GpSafety:
    """Fit the GP to already-thinned training points (N, 2) (m)."""
    points = np.asarray(points, dtype=float).reshape(-1, 2)
    origin = points[0] if len(points) else np.zeros(2)
    beta = fit_weights(
        pairwise_sq_distances(points - origin),
        length_scale=length_scale,
        sigma_f=sigma_f,
        sigma_y=sigma_y,
    )
    return GpSafety(points.copy(), beta, length_scale, sigma_f, robot_radius)


def evaluate(
    points: np.ndarray,
    beta: np.ndarray,
    queries: np.ndarray,
    *,
    length_scale: float,
    sigma_f: float = 1.0,
    robot_radius: float = 0.1,
) -> np.ndarray:
    """h at many query points (e.g. a viewer's heat map).

    Args:
        points: (N, 2) training points (m). beta: (N,) weights from :func:`fit_weights`.
        queries: (M, 2) query points (m).
    Returns:
        (M,) values of h; ``1`` everywhere when N == 0.
    """
    queries = np.asarray(queries, dtype=float).reshape(-1, 2)
    points = np.asarray(points, dtype=float).reshape(-1, 2)
    if len(points) == 0:
        return np.ones(len(queries))
    diff = queries[:, None, :] - points[None, :, :]
    d2 = np.einsum("mnk,mnk->mn", diff, diff)
    k = np.exp(d2 * (-0.5 / (length_scale * length_scale)))
    return (sigma_f * sigma_f) * (k @ np.asarray(beta, dtype=float)) + (1.0 - robot_radius)


def value_and_grad(
    points: np.ndarray,
    beta: np.ndarray,
    x: float,
    y: float,
    *,
    length_scale: float,
    sigma_f: float = 1.0,
    robot_radius: float = 0.1,
) -> tuple[float, float, float]:
    """``(h, dh/dx, dh/dy)`` at the point (x, y) (m); gradient per m.

    ``grad h(x) = sum_i beta_i k(x, X_i) (X_i - x) / ell^2``.
    """
    if len(points) == 0:
        return 1.0, 0.0, 0.0
    dx = points[:, 0] - x
    dy = points[:, 1] - y
    inv = 1.0 / (length_scale * length_scale)
    wk = np.exp((dx * dx + dy * dy) * (-0.5 * inv)) * beta
    s2 = sigma_f * sigma_f
    h = s2 * float(wk.sum()) + 1.0 - robot_radius
    gx = s2 * inv * float(wk @ dx)
    gy = s2 * inv * float(wk @ dy)
    return h, gx, gy
