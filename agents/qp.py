"""The IB-CE-CBFQP (ALGORITHM.md section 4): OSQP set up once per robot, plus an exact solver.

    minimise   |u - u_nom|^2
    subject to grad_h . u >= c - h                  (CBF row)
               u_cir . u >= k_sts                   (circulation row; optional)
               |u_x|, |u_y| <= bound                (input bounds)

The OSQP workspace is created once with a fixed sparsity pattern; each solve only
updates the matrix values and vectors (``update_data_mat`` / ``update_data_vec``),
with warm start, tight tolerances and solution polishing.

OSQP (ADMM) is not reliable on this problem when it is nearly degenerate: while a
hold forces ``k_sts = k_abs`` next to the input bound, the feasible set is a sliver
a few 1e-6 m/s wide, and OSQP needs thousands of iterations or wrongly reports
"primal infeasible" (about 1 step in 5 of the nonconvex reference run). Every OSQP
answer is therefore checked, and whatever OSQP does not deliver within its iteration
budget is solved by :func:`solve_exact`, an exact active-set enumeration for two
variables (the published code used DAQP, also an active-set solver).

A decoupled auxiliary variable ``s`` with ``min s^2`` s.t. ``s >= 1`` is part of the
problem. It does not change ``u``; it keeps one constraint always active, because
OSQP's C library prints "Polishing not needed" to stdout (whatever ``verbose`` says)
whenever no constraint is active, which would corrupt the output of the tools.

Feasibility: a problem whose CBF or circulation row cannot be met with a slack of at
least :data:`FEASIBILITY_TOL` (m/s) inside the input box is treated as infeasible,
like the published implementation's solver (DAQP, primal tolerance 1e-6) does.
"""

from __future__ import annotations

import math
from types import SimpleNamespace
from typing import NamedTuple

import numpy as np

# The compiled OSQP solver, used directly: the Python wrapper's per-call bookkeeping
# costs more than the solve of this 3-variable problem.
import osqp.ext_builtin as _osqp

#: Minimum slack (m/s) a row must be able to reach within the input box to count as feasible.
FEASIBILITY_TOL = 1e-6
#: Largest constraint violation (m/s) accepted from the solver.
CONSTRAINT_TOL = 1e-7

_INF = float(_osqp.OSQP_INFTY)


def solve_exact(
    unom: tuple[float, float],
    rows: list[tuple[float, float, float]],
    *,
    box: float | None = None,
    tol: float = 1e-12,
) -> tuple[float, float] | None:
    """Exact minimiser of ``|u - unom|^2`` s.t. ``ax ux + ay uy >= b`` for every row.

    A primal active-set enumeration for two variables: the optimum of this strictly
    convex problem is ``unom`` itself, its projection onto one violated row, or the
    vertex of two rows with non-negative multipliers (KKT); the first candidate that
    passes the KKT test is the unique optimum. ``None`` if no candidate is feasible
    (within ``tol`` m/s per unit row normal).

    Args:
        unom: the point to project (m/s).
        rows: ``(ax, ay, b)`` half-planes ``a . u >= b``; rows with a = 0 must hold
            (b <= 0) or the problem is infeasible.
        box: if given, also ``|u_x|, |u_y| <= box`` (m/s); the box-only optimum
            (``unom`` clipped) is tried first.
        tol: feasibility slack allowed, relative to |a|.
    """
    x0, y0 = unom
    live = []
    for ax, ay, b in rows:
        n = math.hypot(ax, ay)
        if n == 0.0:
            if b > tol:
                return None
            continue
        live.append((ax / n, ay / n, b / n))
    if box is not None:
        cx, cy = min(max(x0, -box), box), min(max(y0, -box), box)
        for ax, ay, b in live:
            if ax * cx + ay * cy - b < -tol:
                break
        else:  # the optimum over the box alone meets every other row
            return cx, cy
        live += [(1.0, 0.0, -box), (-1.0, 0.0, -box), (0.0, 1.0, -box), (0.0, -1.0, -box)]

    def feasible(x: float, y: float) -> bool:
        for ax, ay, b in live:
            if ax * x + ay * y - b < -tol:
                return False
        return True

    if box is None and feasible(x0, y0):
        return x0, y0
    for ax, ay, b in live:
        t = b - (ax * x0 + ay * y0)
        if t > 0.0:  # violated by unom: projecting onto it is a candidate
            x, y = x0 + t * ax, y0 + t * ay
            if feasible(x, y):
                return x, y
    m = len(live)
    for i in range(m):
        ax, ay, b = live[i]
        for j in range(i + 1, m):
            cx, cy, d = live[j]
            det = ax * cy - ay * cx
            if abs(det) < 1e-15:
                continue
            x = (b * cy - ay * d) / det
            y = (ax * d - b * cx) / det
            # multipliers of 2 (u - unom) = li a_i + lj a_j
            rx, ry = 2.0 * (x - x0), 2.0 * (y - y0)
            li = (rx * cy - ry * cx) / det
            lj = (ax * ry - ay * rx) / det
            if li >= -1e-12 and lj >= -1e-12 and feasible(x, y):
                return x, y
    return None


#: QP back ends: "osqp" (OSQP, with the exact solver when OSQP does not deliver a
#: verified solution within its iteration budget) and "exact" (the exact solver only).
BACKENDS: tuple[str, ...] = ("osqp", "exact")


class QpResult(NamedTuple):
    """Outcome of one solve.

    Attributes:
        feasible: True if ``(ux, uy)`` is the solution.
        ux, uy: the solution (m/s); NaN when not ``feasible``.
        status: "solved", or why there is no solution.
        solver: who produced the answer: "osqp", "exact" (active-set enumeration,
            also used when OSQP fails), or "precheck" (infeasible before solving).
        iterations: ADMM iterations OSQP used (0 if it was not called).
        osqp_status: OSQP's own status string ("" if it was not called).
    """

    feasible: bool
    ux: float
    uy: float
    status: str
    solver: str
    iterations: int = 0
    osqp_status: str = ""


def _csc(
    shape: tuple[int, int], data: list[float], indices: list[int], indptr: list[int]
) -> object:
    itype = np.int64 if _osqp.OSQP_USE_LONG else np.int32
    return _osqp.CSC(
        SimpleNamespace(
            shape=shape,
            nnz=len(indices),
            data=np.asarray(data, dtype=np.float64),
            indices=np.asarray(indices, dtype=itype),
            indptr=np.asarray(indptr, dtype=itype),
        )
    )


class CbfQp:
    """The filter QP of one robot, with one OSQP workspace set up once.

    Args:
        bound: per-axis input bound (m/s), > 0.
        backend: one of :data:`BACKENDS`.
        eps: OSQP absolute and relative tolerance.
        max_iter: OSQP iteration budget per solve; nearly degenerate problems (a thin
            feasible sliver, common while a hold forces ``k_sts = k_abs``) need
            thousands of ADMM iterations or are wrongly declared infeasible, and go to
            the exact solver instead.
    """

    def __init__(
        self, *, bound: float, backend: str = "osqp", eps: float = 1e-10, max_iter: int = 100
    ) -> None:
        if not (math.isfinite(bound) and bound > 0.0):
            raise ValueError(f"bound must be a finite positive speed (m/s), got {bound!r}")
        if backend not in BACKENDS:
            raise ValueError(f"backend must be one of {', '.join(BACKENDS)}, got {backend!r}")
        self.bound = float(bound)
        self.backend = backend
        b = self.bound
        settings = _osqp.OSQPSettings()
        _osqp.osqp_set_default_settings(settings)
        settings.verbose = False
        settings.eps_abs = eps
        settings.eps_rel = eps
        settings.eps_prim_inf = 1e-12  # infeasibility is decided by the prechecks
        settings.polishing = True
        settings.warm_starting = True
        settings.max_iter = max_iter
        self._settings = settings
        self._q = np.zeros(3)
        self._l_initial = np.array([-_INF, -_INF, -b, -b, 1.0])
        self._l = self._l_initial.copy()
        self._u = np.array([_INF, _INF, b, b, _INF])
        self._ax = np.ones(7)
        self._zero_y = np.zeros(5)
        self.reset()

    def reset(self) -> None:
        """Back to the state after construction: a fresh OSQP workspace (no warm start,
        initial rho), so the same problems give bit-identical answers again."""
        # variables (ux, uy, s); rows: 0 CBF, 1 circulation, 2 ux, 3 uy, 4 s
        p = _csc((3, 3), [2.0, 2.0, 2.0], [0, 1, 2], [0, 1, 2, 3])
        a = _csc((5, 3), [1.0] * 7, [0, 1, 2, 0, 1, 3, 4], [0, 3, 6, 7])
        self._solver = _osqp.OSQPSolver(
            p, np.zeros(3), a, self._l_initial, self._u, 5, 3, self._settings
        )

    def _warm(self, ux: float, uy: float) -> None:
        self._solver.warm_start(np.array([ux, uy, 1.0]), self._zero_y)

    def solve(
        self,
        unom: tuple[float, float],
        grad: tuple[float, float],
        cbf_rhs: float,
        cir: tuple[float, float] | None = None,
        k_sts: float = 0.0,
    ) -> QpResult:
        """Solve for u (m/s).

        Args:
            unom: nominal input u_nom (m/s).
            grad: grad h (per m).
            cbf_rhs: right-hand side ``c - gamma(h)`` of the CBF row.
            cir: unit circulation direction, or None for no circulation row.
            k_sts: circulation bound (m/s), used when ``cir`` is given.
        """
        b = self.bound
        gx, gy = grad
        # Feasibility within tolerance: the best each row can do inside the box.
        if b * (abs(gx) + abs(gy)) - cbf_rhs < FEASIBILITY_TOL * max(1.0, math.hypot(gx, gy)):
            return QpResult(
                False, math.nan, math.nan, "infeasible: CBF row vs input bounds", "precheck"
            )
        if cir is not None and b * (abs(cir[0]) + abs(cir[1])) - k_sts < FEASIBILITY_TOL:
            return QpResult(
                False, math.nan, math.nan, "infeasible: circulation row vs input bounds", "precheck"
            )
        iterations = 0
        osqp_status = ""
        if self.backend == "osqp":
            res = self._solve_osqp(unom, grad, cbf_rhs, cir, k_sts)
            if res.feasible:
                return res
            iterations, osqp_status = res.iterations, res.osqp_status
        rows = [(gx, gy, cbf_rhs)]
        if cir is not None:
            rows.append((cir[0], cir[1], k_sts))
        x = solve_exact(unom, rows, box=b)
        if x is None:
            return QpResult(
                False, math.nan, math.nan, "infeasible", "exact", iterations, osqp_status
            )
        ux = min(max(x[0], -b), b)
        uy = min(max(x[1], -b), b)
        if osqp_status:
            self._warm(ux, uy)
        return QpResult(True, ux, uy, "solved", "exact", iterations, osqp_status)

    def _solve_osqp(self, unom, grad, cbf_rhs, cir, k_sts) -> QpResult:
        gx, gy = grad
        ax = self._ax
        lo = self._l
        ax[0] = gx
        ax[3] = gy
        lo[0] = cbf_rhs
        if cir is None:
            ax[1] = 0.0
            ax[4] = 0.0
            lo[1] = -_INF
        else:
            ax[1], ax[4] = cir
            lo[1] = k_sts
        q = self._q
        q[0] = -2.0 * unom[0]
        q[1] = -2.0 * unom[1]
        solver = self._solver
        solver.update_data_mat(None, None, ax, None)
        solver.update_data_vec(q, lo, None)
        solver.solve()
        info = solver.info
        status = info.status
        if status != "solved":
            return QpResult(False, math.nan, math.nan, status, "osqp", info.iter, status)
        x = solver.solution.x
        ux, uy = float(x[0]), float(x[1])
        b = self.bound
        viol = max(
            cbf_rhs - (gx * ux + gy * uy),
            (k_sts - (ax[1] * ux + ax[4] * uy)) if cir is not None else 0.0,
            abs(ux) - b,
            abs(uy) - b,
        )
        if not viol <= CONSTRAINT_TOL:
            return QpResult(False, math.nan, math.nan, status, "osqp", info.iter, status)
        # polishing leaves rounding-level excursions past the box; clip them
        ux = min(max(ux, -b), b)
        uy = min(max(uy, -b), b)
        return QpResult(True, ux, uy, "solved", "osqp", info.iter, status)
