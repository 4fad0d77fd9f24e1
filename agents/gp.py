"""LiDAR Gaussian-process safety function h(x) (docs/algorithm.md section 4).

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
from typing import TYPE_CHECKING, NamedTuple

import numpy as np

if TYPE_CHECKING:
    from agents.params import FilterParams

try:  # the gufunc behind np.linalg.solve, without its ~3 us of Python-level checks
    from numpy.linalg._umath_linalg import solve1 as _solve1
except ImportError:  # pragma: no cover - other NumPy layouts
    _solve1 = None

#: GP training target of every kept point, about the prior mean 1 (label -1).
TARGET = -2.0

#: no return positions (complex, m): :attr:`LidarSafety.returns` before a call with returns
_NO_RETURNS = np.zeros(0, dtype=np.complex128)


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
    kept before it (a pair within ~1e-15 m of exactly ``min_distance`` goes either
    way: distances come from the Gram identity). Equivalent form used here: keep
    the first remaining point, drop every remaining point within ``min_distance``
    of it, repeat; so the work is one pass per *kept* point, on bit masks.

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


def fit_params(points: np.ndarray, params: FilterParams) -> GpSafety:
    """:func:`fit` with the GP parameters of an :class:`agents.params.FilterParams`."""
    return fit(
        points,
        length_scale=params.length_scale,
        sigma_f=params.gp_sigma_f,
        sigma_y=params.gp_sigma_y,
        robot_radius=params.robot_radius,
    )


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


class LocalSafety(NamedTuple):
    """h and grad h at one query point, with the GP behind it (from :func:`safety_at`).

    Attributes:
        kept: (N,) indices of the kept input points, increasing.
        points: (N, 2) the kept points (m), in the input's frame.
        beta: (N,) GP weights.
        h: safety value at the query point.
        grad: (gx, gy), grad h at the query point (per m).
    """

    kept: np.ndarray
    points: np.ndarray
    beta: np.ndarray
    h: float
    grad: tuple[float, float]


class LidarSafety:
    """Thinning, GP fit and h / grad h at one query point, fused for speed.

    The same numbers as :func:`thin_indices`, :func:`fit_weights` and
    :func:`value_and_grad` in sequence (to rounding). Every squared distance comes
    from one matrix product ``[p, |p|^2, 1] [-2p, 1, |p|^2]^T`` with the query point
    riding along as an extra point, so its kernel vector comes out of the same
    exponential as the training matrix. Buffers are allocated once, for up to
    ``capacity`` points; calling the object does not change what it computes next.

    Args:
        capacity: most points per call (e.g. the number of LiDAR rays).
        min_distance: d_min (m) of the thinning.
        length_scale, sigma_f, sigma_y, robot_radius: the GP (see module docstring).
    """

    def __init__(
        self,
        capacity: int,
        *,
        min_distance: float,
        length_scale: float,
        sigma_f: float = 1.0,
        sigma_y: float = 0.01,
        robot_radius: float = 0.1,
    ) -> None:
        self.capacity = int(capacity)
        rows = (self.capacity + 8) & ~7
        self._left = np.zeros((rows, 4))  # rows [x, y, |p|^2, 1]
        self._left[:, 3] = 1.0
        self._left_xy = self._left.view(np.complex128)[:, 0]  # x + i y of every row
        self._d2 = np.zeros(rows * rows)
        self._near = np.zeros(rows * rows, dtype=bool)
        self._k = np.zeros((self.capacity + 1) ** 2)
        self._target = np.full(self.capacity, TARGET)
        self._scale = -0.5 / (length_scale * length_scale)
        # the Gram map scaled by -1/(2 ell^2): products are kernel exponents directly
        self._gram = _GRAM * self._scale
        # a 0-d float64 array: as an ufunc operand ~0.15 us cheaper than a Python float
        self._near_exp = np.array(self._scale * (min_distance * min_distance))
        self._inv_l2 = 1.0 / (length_scale * length_scale)
        self._s2 = sigma_f * sigma_f
        self._noise = sigma_y * sigma_y
        self._offset = 1.0 - robot_radius
        self._xy = np.zeros(2)  # the query point of :meth:`value_at`
        self._scale_0d = np.array(self._scale)  # (see _near_exp)
        # views into the buffers, made once per size: slicing costs as much as the math
        self._views_m: dict[int, tuple] = {}
        self._views_n: dict[int, tuple] = {}
        #: the last :meth:`from_rays` call's return positions (see there)
        self.returns: np.ndarray = _NO_RETURNS

    def __call__(
        self, points: np.ndarray, sq_norms: np.ndarray, qx: float, qy: float
    ) -> LocalSafety:
        """Evaluate at the query point (qx, qy).

        Args:
            points: (M, 2) detected points (m), relative to a nearby origin
                (|p| <~ 1 m), in thinning order (ray order); M <= capacity.
            sq_norms: (M,) their squared norms |p|^2 (m^2), e.g. range^2.
            qx, qy: the query point (m), relative to the same origin.
        Returns:
            A :class:`LocalSafety`; with M == 0: nothing kept, h = 1, grad = (0, 0).
        """
        m = self._check(len(points))
        if m == 0:
            return self._nothing()
        left = self._left
        left[:m, :2] = points
        left[:m, 2] = sq_norms
        return self._evaluate(m, qx, qy)

    def from_rays(
        self, directions: np.ndarray, ranges: np.ndarray, qx: float, qy: float
    ) -> LocalSafety:
        """The same for LiDAR returns at ``ranges * directions`` from the origin.

        Args:
            directions: (M,) complex unit vectors ``cos a + i sin a`` of each return's
                world-frame angle a, in ray order.
            ranges: (M,) ranges (m), float64 or float32 (the sums are float64 anyway).
            qx, qy: the query point (m), relative to the scan origin.

        Also sets :attr:`returns`, ``directions * ranges`` bit for bit: (M,) complex
        positions ``x + i y`` (m) of the returns relative to the scan origin, a view into
        a buffer the next call overwrites (the filter's straight-way test reads it
        instead of computing the product again).
        """
        m = self._check(len(ranges))
        if m == 0:
            self.returns = _NO_RETURNS
            return self._nothing()
        views = self._views_m.get(m) or self._make_views_m(m)
        self.returns = np.multiply(directions, ranges, out=views[0])
        np.multiply(ranges, ranges, out=views[1], dtype=np.float64)
        return self._evaluate(m, qx, qy)

    def _check(self, m: int) -> int:
        if m > self.capacity:
            raise ValueError(f"{m} points exceed the capacity {self.capacity} of this LidarSafety")
        return m

    def value_at(self, points: np.ndarray, beta: np.ndarray, x: float, y: float) -> float:
        """h at (x, y) (m) of an earlier fit of this kernel: its kept ``points`` (N, 2)
        and weights ``beta`` (N,), e.g. a :class:`LocalSafety`'s, in the frame of (x, y).
        The value :func:`evaluate` gives, without its array handling (a step's hot path)."""
        # the same operations as ``points - (x, y)``, ``(q * q).sum(axis=1)`` (a sum of two
        # columns is their plain sum) and the exponential, without converting the tuple or
        # reducing along an axis: ~1 us less a step
        xy = self._xy
        xy[0] = x
        xy[1] = y
        q = points - xy
        q *= q
        d = q[:, 0] + q[:, 1]
        d *= self._scale_0d
        return float(np.exp(d, out=d) @ beta) * self._s2 + self._offset

    @staticmethod
    def _nothing() -> LocalSafety:
        nothing = np.zeros(0, dtype=np.intp)
        return LocalSafety(nothing, np.zeros((0, 2)), np.zeros(0), 1.0, (0.0, 0.0))

    def _make_views_m(self, m: int) -> tuple:
        """Views for m input points: x + i y and |p|^2 of the inputs; the mp rows (inputs,
        query, zero padding to a multiple of 8), the (mp, mp) exponents, the near mask
        and its diagonal, and the bytes per packed row."""
        mp = (m + 8) & ~7
        views = (
            self._left_xy[:m],
            self._left[:m, 2],
            self._left[:mp],
            self._d2[: mp * mp].reshape(mp, mp),
            self._d2[: mp * mp],
            self._near[: mp * mp],
            self._near[: mp * mp : mp + 1],
            mp >> 3,
        )
        self._views_m[m] = views
        return views

    def _make_views_n(self, n: int) -> tuple:
        """Views for n kept points: the (n+1, n+1) kernel block (query last), its
        diagonal, the training matrix, the query's kernel row, and the targets."""
        k = self._k[: (n + 1) * (n + 1)].reshape(n + 1, n + 1)
        views = (k, k.ravel()[:: n + 2], k[:n, :n], k[n, :n], self._target[:n])
        self._views_n[n] = views
        return views

    def _evaluate(self, m: int, qx: float, qy: float) -> LocalSafety:
        """Rows 0..m-1 of the left buffer hold [x, y, |p|^2, 1]."""
        views = self._views_m.get(m) or self._make_views_m(m)
        _, _, left, d2, d2_flat, near, near_diagonal, row_bytes = views
        self._left_xy[m] = complex(qx, qy)
        self._left[m, 2] = qx * qx + qy * qy
        # [x, y, |p|^2, 1] . s [-2x, -2y, 1, |p|^2] = s |a - b|^2 for every pair, with the
        # kernel's s = -1 / (2 ell^2): "within d_min" is "exponent >= s d_min^2"
        right = np.dot(self._gram, left.T)
        np.dot(left, right, out=d2)
        np.greater_equal(d2_flat, self._near_exp, out=near)
        near_diagonal[...] = True  # every point drops itself (also with d_min = 0)
        # row i as a big-endian integer: column j is bit (8 row_bytes - 1 - j), so the
        # first point still alive is the highest set bit
        bits = np.packbits(near).tobytes()
        width = row_bytes << 3
        alive = ((1 << m) - 1) << (width - m)
        kept: list[int] = []
        keep = kept.append
        from_bytes = int.from_bytes
        while alive:
            i = width - alive.bit_length()
            keep(i)
            start = i * row_bytes
            alive &= ~from_bytes(bits[start : start + row_bytes], "big")  # i and its near
        n = len(kept)
        kept.append(m)
        ext = np.array(kept)
        rows = left.take(ext, axis=0)  # kept points, then the query point
        k, diagonal, k_train, k_query, target = self._views_n.get(n) or self._make_views_n(n)
        np.dot(rows, right.take(ext, axis=1), out=k)
        np.exp(k, out=k)
        if self._s2 != 1.0:
            k *= self._s2
        diagonal[...] = self._s2 + self._noise  # k(x, x) + sigma_y^2
        beta = _solve(k_train, target)
        # w @ [x, y, |p|^2, 1] = (sum w x, sum w y, -, sum w); k_query holds sigma_f^2
        sx, sy, _, sw = np.dot(k_query * beta, rows[:n]).tolist()
        il = self._inv_l2
        return LocalSafety(
            ext[:n],
            rows[:n, :2],
            beta,
            sw + self._offset,
            ((sx - qx * sw) * il, (sy - qy * sw) * il),
        )


#: [x, y, |p|^2, 1] -> [-2x, -2y, 1, |p|^2]
_GRAM = np.array(
    [[-2.0, 0.0, 0.0, 0.0], [0.0, -2.0, 0.0, 0.0], [0.0, 0.0, 0.0, 1.0], [0.0, 0.0, 1.0, 0.0]]
)


def _solve(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    return _solve1(a, b) if _solve1 is not None else np.linalg.solve(a, b)
