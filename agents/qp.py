"""The IB-CE-CBFQP (docs/algorithm.md section 5): OSQP set up once per robot, plus exact.

    minimise   |u - u_nom|^2
    subject to grad_h . u >= c - h                  (CBF row)
               u_cir . u >= k_sts                   (circulation row; optional)
               |u_x|, |u_y| <= bound                (input bounds)

The OSQP workspace is created once with a fixed sparsity pattern and constant
vectors; each solve updates only the matrix values, in one ``update_data_mat`` call
(see "Formulation" below).
OSQP runs with settings for this tiny, well-scaled problem: no Ruiz scaling, a fixed
rho, warm start, a termination check every iteration at a loose tolerance, and
solution polishing. ADMM only has to find the active set; polishing then solves the
KKT system of that active set, so an answer is exact to rounding or it is wrong.
Every OSQP answer is therefore certified with the KKT conditions (primal and dual
feasibility, stationarity, complementarity; :data:`KKT_TOL`) before it is used.

OSQP (ADMM) is not reliable on this problem when it is nearly degenerate: while a
hold forces ``k_sts = k_abs`` next to the input bound, the feasible set is a sliver
a few 1e-6 m/s wide, ADMM cannot resolve it at its tolerance, guesses a wrong
active set and polishing fails (about 1 step in 4 of the nonconvex reference run).
Whatever OSQP does not deliver, certified, within its iteration budget is solved by
:func:`solve_exact`, an exact active-set enumeration for two variables (the
published code used DAQP, also an active-set solver).

Before either solver: when u_nom clipped to the input box meets every row, it is the
optimum (the box-only optimum is feasible), returned as it is (``solver = "box"``; about
one QP in four on swap4, where OSQP's polished answer is this same point bit for bit);
OSQP is then warm-started there, about where its own answer would have left it.

Formulation given to OSQP: variables ``(u_x, u_y, s)`` with ``s`` fixed to 1 by an
equality row, so that every number of the problem sits in a matrix:

    minimise   |u - s u_nom|^2 + s^2                 (P depends on u_nom; q = 0)
    subject to grad_h . u - (c - h) s >= 0,   u_cir . u - k_sts s >= 0,
               -bound <= u_x, u_y <= bound,   s = 1

which is the QP above at ``s = 1`` (plus the constant 1). Without a circulation row
its row is ``s >= 0``, never active. The equality row also keeps one constraint
always active: OSQP's C library prints "Polishing not needed" to stdout (whatever
``verbose`` says) when no constraint is active, which would corrupt the tools' output.

Feasibility: a problem whose CBF or circulation row cannot be met with a slack of at
least :data:`FEASIBILITY_TOL` (m/s) inside the input box is treated as infeasible,
like the published implementation's solver (DAQP, primal tolerance 1e-6) does.
"""

from __future__ import annotations

import importlib.machinery
import importlib.util
import math
import sys
from pathlib import Path
from types import ModuleType, SimpleNamespace
from typing import NamedTuple

import numpy as np


def _load_osqp_solver() -> ModuleType:
    """The compiled OSQP solver (``osqp.ext_builtin``), loaded without the ``osqp``
    package's ``__init__``.

    The filter uses the extension directly: the Python wrapper's per-call bookkeeping
    costs more than the solve of this 3-variable problem. The package's ``__init__``
    imports that wrapper and, with it, jinja2 (for code generation): 3.1 MiB of RSS and
    of private memory in every agent process. (scipy.sparse still comes: the extension's
    ``CSC`` constructor imports it.) The module is registered under its own name, so a
    later ``import osqp`` uses this same one (a pybind11 module must not be initialised
    twice). Falls back to the ordinary import when the package is laid out differently.
    """
    name = "osqp.ext_builtin"
    if name in sys.modules:
        return sys.modules[name]
    spec = None if "osqp" in sys.modules else importlib.util.find_spec("osqp")
    for folder in (spec.submodule_search_locations or []) if spec else []:
        for suffix in importlib.machinery.EXTENSION_SUFFIXES:
            path = Path(folder) / f"ext_builtin{suffix}"
            if path.is_file():
                loader = importlib.machinery.ExtensionFileLoader(name, str(path))
                ext_spec = importlib.util.spec_from_file_location(name, path, loader=loader)
                module = importlib.util.module_from_spec(ext_spec)
                loader.exec_module(module)
                sys.modules[name] = module
                return module
    import osqp.ext_builtin

    return osqp.ext_builtin


_osqp = _load_osqp_solver()
# The extension's CSC constructor imports scipy.sparse the first time a problem is set up.
# Import it with this module instead: set up inside a controller's first step, that
# import (0.3 s on an idle machine, 2 s at load 10) ran past the agent's 1 s step
# deadline, the first command became zero and lockstep runs stopped being reproducible.
import scipy.sparse  # noqa: E402, F401

#: Minimum slack (m/s) a row must be able to reach within the input box to count as feasible.
FEASIBILITY_TOL = 1e-6
#: Circulation rows with less slack than this (m/s) inside the box: ADMM's tolerance is
#: wider than the feasible set, so the exact solver answers them.
SLIVER_TOL = 1e-3
#: Tolerance (m/s) of the KKT certificate of an OSQP answer, rows normalised to unit
#: normals: constraint violation, wrong-signed multiplier, multiplier of an inactive
#: row, stationarity residual.
KKT_TOL = 1e-9

_INF = float(_osqp.OSQP_INFTY)
_SOLVED = int(_osqp.OSQP_SOLVED)


def _vertices(live: list[tuple[float, float, float]]):
    """Each pair of rows ``a . u = b`` that meet in one point: ``(x, y, ax, ay, cx, cy,
    det)``, the point and the two unit normals (rows with nearly parallel normals skipped)."""
    m = len(live)
    for i in range(m):
        ax, ay, b = live[i]
        for j in range(i + 1, m):
            cx, cy, d = live[j]
            det = ax * cy - ay * cx
            if abs(det) < 1e-15:
                continue
            yield (b * cy - ay * d) / det, (ax * d - b * cx) / det, ax, ay, cx, cy, det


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
    for x, y, ax, ay, cx, cy, det in _vertices(live):
        # multipliers of 2 (u - unom) = li a_i + lj a_j
        rx, ry = 2.0 * (x - x0), 2.0 * (y - y0)
        li = (rx * cy - ry * cx) / det
        lj = (ax * ry - ay * rx) / det
        if li >= -1e-12 and lj >= -1e-12 and feasible(x, y):
            return x, y
    return None


def best_along(
    direction: tuple[float, float], rows: list[tuple[float, float, float]], *, box: float
) -> tuple[float, float] | None:
    """The point of ``{|u_x|, |u_y| <= box, a . u >= b for every row}`` furthest along
    ``direction`` (m/s): a vertex of that polygon, found by enumerating the vertices
    (pairs of rows and box sides). ``None`` if the polygon is empty.

    >>> best_along((1.0, 1.0), [], box=0.1)
    (0.1, 0.1)
    >>> best_along((1.0, 0.0), [(-1.0, 0.0, -0.05)], box=0.1)  # u_x <= 0.05
    (0.05, -0.1)
    """
    live = [(1.0, 0.0, -box), (-1.0, 0.0, -box), (0.0, 1.0, -box), (0.0, -1.0, -box)]
    for ax, ay, b in rows:
        n = math.hypot(ax, ay)
        if n > 0.0:
            live.append((ax / n, ay / n, b / n))
        elif b > 1e-12:
            return None
    dx, dy = direction
    best, best_val = None, -math.inf
    for x, y, *_ in _vertices(live):
        if all(px * x + py * y - q >= -1e-12 for px, py, q in live):
            val = dx * x + dy * y
            if val > best_val:
                best, best_val = (x, y), val
    return best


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
            also used when OSQP fails), "box" (u_nom clipped to the input box meets
            every row: the optimum, without a solver) or "precheck" (infeasible before
            solving).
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
        eps: OSQP absolute and relative tolerance of ADMM; it only has to be tight
            enough to identify the active set, polishing does the rest.
        rho: OSQP's ADMM step size (fixed; 1 suits a unit Hessian and unit rows).
        max_iter: OSQP iteration budget per solve; nearly degenerate problems (a thin
            feasible sliver, common while a hold forces ``k_sts = k_abs``) need
            thousands of ADMM iterations or are wrongly declared infeasible, and go to
            the exact solver instead.
    """

    def __init__(
        self,
        *,
        bound: float,
        backend: str = "osqp",
        eps: float = 1e-3,
        rho: float = 1.0,
        max_iter: int = 50,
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
        # ADMM only has to identify the active set; polishing makes the answer exact.
        settings.eps_abs = eps
        settings.eps_rel = eps
        settings.eps_prim_inf = 1e-12  # infeasibility is decided by the prechecks
        settings.polishing = True
        settings.warm_starting = True
        settings.check_termination = 1  # stop as soon as the tolerance is met
        settings.scaling = 0  # unit Hessian, unit-norm rows: nothing to equilibrate
        settings.rho = rho
        settings.adaptive_rho = 0  # a fixed rho: no refactorisation, fewer iterations here
        settings.max_iter = max_iter
        self._settings = settings
        # rows: 0 CBF, 1 circulation, 2 u_x, 3 u_y, 4 s (see the module docstring)
        self._lower = np.array([0.0, 0.0, -b, -b, 1.0])
        self._upper = np.array([_INF, _INF, b, b, 1.0])
        # upper triangle of P by columns: (0,0) (1,1) (0,2) (1,2) (2,2)
        self._px = np.array([2.0, 2.0, 0.0, 0.0, 2.0])
        # A by columns: u_x in rows 0 1 2, u_y in rows 0 1 3, s in rows 0 1 4
        self._ax = np.array([0.0, 0.0, 1.0, 0.0, 0.0, 1.0, 0.0, 1.0, 1.0])
        self._warm_x = np.array([0.0, 0.0, 1.0])
        self._warm_y = np.zeros(5)
        self.reset()

    def reset(self) -> None:
        """Back to the state after construction: a fresh OSQP workspace (no warm start,
        initial rho), so the same problems give bit-identical answers again."""
        p = _csc((3, 3), [2.0, 2.0, 0.0, 0.0, 2.0], [0, 1, 0, 1, 2], [0, 1, 2, 5])
        a = _csc(
            (5, 3), [0.0, 0.0, 1.0, 0.0, 0.0, 1.0, 0.0, 1.0, 1.0],
            [0, 1, 2, 0, 1, 3, 0, 1, 4], [0, 3, 6, 9],
        )  # fmt: skip
        self._solver = _osqp.OSQPSolver(
            p, np.zeros(3), a, self._lower, self._upper, 5, 3, self._settings
        )
        # live views of the workspace's info and solution (each property access makes
        # a new wrapper; these see every later solve)
        self._info = self._solver.info
        self._solution = self._solver.solution

    def _warm(self, unom: tuple[float, float], ux: float, uy: float) -> None:
        """Warm start at u (m/s), s = 1, with the multiplier of the s row that makes
        the s component of the stationarity condition hold (the others zero)."""
        unx, uny = unom
        x, y = self._warm_x, self._warm_y
        x[0] = ux
        x[1] = uy
        y[4] = 2.0 * (unx * ux + uny * uy - unx * unx - uny * uny - 1.0)
        self._solver.warm_start(x, y)

    def solve(
        self,
        unom: tuple[float, float],
        grad: tuple[float, float],
        cbf_rhs: float,
        cir: tuple[float, float] | None = None,
        k_sts: float = 0.0,
        limits: list[tuple[float, float, float]] | None = None,
    ) -> QpResult:
        """Solve for u (m/s).

        Args:
            unom: nominal input u_nom (m/s).
            grad: grad h (per m).
            cbf_rhs: right-hand side ``c - gamma(h)`` of the CBF row.
            cir: unit circulation direction, or None for no circulation row.
            k_sts: circulation bound (m/s), used when ``cir`` is given.
            limits: more rows ``(ax, ay, b)``, ``a . u >= b`` (b in m/s per unit of a):
                the robot's actuator limits (:meth:`agents.filter.SafetyFilter.
                reachable_rows`). With rows here the problem goes to the exact solver.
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
        if limits:  # the exact solver, which makes the box-clip test below itself
            return self._solve_limited(unom, grad, cbf_rhs, cir, k_sts, limits)
        # u_nom clipped to the box meets every row: the optimum, no solver needed (the
        # module docstring). The warm start puts OSQP about where its own answer would
        # have left it (without it, later answers drift by rounding: swap-16 s1's mean
        # |d omega| moved in the 14th digit; with it, 3 of 22448 commands differ, by 1e-17).
        ux = min(max(unom[0], -b), b)
        uy = min(max(unom[1], -b), b)
        if gx * ux + gy * uy >= cbf_rhs and (cir is None or cir[0] * ux + cir[1] * uy >= k_sts):
            if self.backend == "osqp":
                self._warm(unom, ux, uy)
            return QpResult(True, ux, uy, "solved", "box")
        iterations = 0
        osqp_status = ""
        # A feasible set thinner than ADMM's tolerance (the circulation row held at the
        # input bound leaves a sliver at a corner of the box) is beyond OSQP at eps 1e-3:
        # such a problem goes to the exact solver directly instead of after a failed try.
        sliver = cir is not None and b * (abs(cir[0]) + abs(cir[1])) - k_sts < SLIVER_TOL
        if self.backend == "osqp" and not sliver:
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
            self._warm(unom, ux, uy)
        return QpResult(True, ux, uy, "solved", "exact", iterations, osqp_status)

    def _solve_limited(self, unom, grad, cbf_rhs, cir, k_sts, limits) -> QpResult:
        """The QP with the actuator rows too, by the exact solver (OSQP's workspace has
        the five rows of the module docstring only)."""
        rows = [(grad[0], grad[1], cbf_rhs), *limits]
        if cir is not None:
            rows.append((cir[0], cir[1], k_sts))
        x = solve_exact(unom, rows, box=self.bound)
        if x is None:
            why = "infeasible within the actuator limits"
            return QpResult(False, math.nan, math.nan, why, "exact")
        b = self.bound
        return QpResult(True, min(max(x[0], -b), b), min(max(x[1], -b), b), "solved", "exact")

    def _solve_osqp(self, unom, grad, cbf_rhs, cir, k_sts) -> QpResult:
        gx, gy = grad
        unx, uny = unom
        px = self._px
        px[2] = -2.0 * unx
        px[3] = -2.0 * uny
        px[4] = 2.0 * (unx * unx + uny * uny) + 2.0
        ax = self._ax
        ax[0] = gx
        ax[3] = gy
        ax[6] = -cbf_rhs
        if cir is None:
            cx = cy = 0.0
            ax[7] = 1.0  # s >= 0: never active
        else:
            cx, cy = cir
            ax[7] = -k_sts
        ax[1] = cx
        ax[4] = cy
        solver = self._solver
        solver.update_data_mat(px, None, ax, None)
        solver.solve()
        sol = self._solution
        ux, uy, _ = sol.x.tolist()
        y0, y1, y2, y3, _ = sol.y.tolist()
        # KKT certificate of (ux, uy) for the QP in u, with every row normalised to a
        # unit normal so that slacks and multipliers are in m/s: each row is met (slack
        # >= -tol), has a multiplier of the right sign, and is active or has no
        # multiplier (complementarity, row by row, so a tiny gradient cannot hide an
        # error); stationarity 2 (u - u_nom) = sum of multiplier * normal. OSQP's y is
        # the multiplier of the unnormalised row, negative at a lower bound, positive at
        # an upper one (P x + A^T y = 0). Only a polished answer can pass this, whatever
        # OSQP's status says, so it alone decides.
        b = self.bound
        tol = KKT_TOL
        ng = math.hypot(gx, gy)
        if ng > 0.0:
            slack0 = (gx * ux + gy * uy - cbf_rhs) / ng
            lam0 = -y0 * ng
        else:  # no CBF row to speak of (the precheck made sure 0 >= c - h)
            slack0, lam0 = 1.0, 0.0
        if cir is not None:
            slack1 = cx * ux + cy * uy - k_sts  # u_cir is a unit vector
            lam1 = -y1
        else:
            slack1, lam1 = 1.0, 0.0
        certified = (
            slack0 >= -tol
            and slack1 >= -tol
            and lam0 >= -tol
            and lam1 >= -tol
            and (slack0 <= tol or lam0 <= tol)
            and (slack1 <= tol or lam1 <= tol)
            and abs(ux) <= b + tol
            and abs(uy) <= b + tol
            and (-tol <= y2 <= tol or (y2 > 0.0 and ux >= b - tol) or (y2 < 0.0 and ux <= tol - b))
            and (-tol <= y3 <= tol or (y3 > 0.0 and uy >= b - tol) or (y3 < 0.0 and uy <= tol - b))
            and abs(2.0 * (ux - unx) + gx * y0 + cx * y1 + y2) <= tol
            and abs(2.0 * (uy - uny) + gy * y0 + cy * y1 + y3) <= tol
        )
        info = self._info
        if not certified:
            status = info.status
            if info.status_val == _SOLVED:
                failed = "polishing failed" if info.status_polish != 1 else "KKT check failed"
                status = f"{status}, {failed}"
            return QpResult(False, math.nan, math.nan, status, "osqp", info.iter, status)
        # polishing leaves rounding-level excursions past the box; clip them
        ux = min(max(ux, -b), b)
        uy = min(max(uy, -b), b)
        return QpResult(True, ux, uy, "solved", "osqp", info.iter, "solved")
