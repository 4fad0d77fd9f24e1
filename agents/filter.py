"""The per-robot safety filter: a scan, a pose and a goal in, a unicycle command out.

:class:`SafetyFilter` holds the only state (hold flag, d0, the previous input and the
OSQP warm start); everything else is the pure functions of :mod:`agents.gp`,
:mod:`agents.circulation`, :mod:`agents.nominal`, :mod:`agents.unicycle` and
:mod:`agents.scan`. One step follows docs/algorithm.md sections 1-7:

1. read the scan (see :mod:`agents.scan` for what NaN, inf, negative ranges mean);
2. u_nom at the look-ahead point of the current pose;
3. detected points -> greedy thinning -> GP -> h, grad h at the look-ahead point;
4. hold logic and k_cir, k_sts, u_cir (depending on the variant);
5. the QP; the SI input is mapped to the unicycle command.

Differences from the published code, on purpose: with nothing detected the input
bounds still hold (u = u_nom clipped per axis, which is the QP's exact answer with
bounds only); a scan that cannot be interpreted, or a non-finite pose or goal, gives
the command (0, 0) with a reason, and leaves the state untouched.

Statuses in :attr:`StepRecord.status`: ``"solved"``, ``"no_obstacle"``,
``"infeasible_kept_previous"`` (the QP had no solution: the previous step's u is
applied again, as the published code does), ``"bad_scan"``, ``"bad_input"``; and for
``ce-cbf`` instead of the infeasible one: ``"solved_past_rate_limits"`` (with
``alpha_max`` or ``accel_max`` set, the QP without its rate bands, which no input
within them met), ``"solved_without_circulation"`` (the QP
without its circulation row), ``"climb"`` (no input meets the CBF row either: the input
closest to the previous one that raises h at a quarter of the fastest rate the bounds
allow) and
``"steepest_ascent"`` (the bounded input that raises h fastest, should that QP fail).
"""

from __future__ import annotations

import math
import time
from collections import deque
from collections.abc import Sequence
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from agents import gp
from agents.circulation import (
    HoldState,
    circulation_coefficient,
    circulation_direction,
    release_hold,
    start_hold,
    status_bound,
)
from agents.direction import way_ahead_matters
from agents.line_of_sight import way_is_clear
from agents.nominal import nominal_input
from agents.params import FilterParams
from agents.policy import Policy
from agents.qp import CbfQp, best_along, solve_exact
from agents.scan import RayTable, read_scan
from agents.scan_filter import FilteredScanReader
from agents.unicycle import si_to_unicycle


@dataclass(frozen=True)
class VariantSpec:
    """What a variant does: circulation row on/off, hold on/off, circulation angle (rad).

    ``policy``: direction and hold by :mod:`agents.direction` instead of the fixed
    ``theta_cir`` and the published hold rule.
    """

    circulation: bool
    hold: bool
    theta_cir: float = math.pi / 2.0
    policy: bool = False


#: variant name -> behaviour. ``ce-cbf`` starts equal to ``ce-cbf-paper``.
VARIANT_SPECS: dict[str, VariantSpec] = {
    "cbf-qp": VariantSpec(circulation=False, hold=False),
    "circulation": VariantSpec(circulation=True, hold=False),
    "ce-cbf-paper": VariantSpec(circulation=True, hold=True),
    "ce-cbf": VariantSpec(circulation=True, hold=True, policy=True),
}

#: Baseline (s) over which ``motion`` measures how h fell: the change between this scan's
#: GP and one at least this old, so that one scan's noise (points thinned differently,
#: a ray more or less) is divided by several steps' worth of time.
MOTION_WINDOW = 0.4

#: Control period (s) the ce-cbf policy's timers count for a step without a dt (the first after
#: a reset, open-loop replays); otherwise they count the observations' dt.
STEP_PERIOD = 0.02


@dataclass
class StepRecord:
    """What the filter did in one step (units: m, m/s, rad/s; h dimensionless).

    ``k_cir``/``k_sts`` are diagnostic only for ``cbf-qp`` (no circulation row).
    ``points`` are the kept GP training points (N, 2), world frame, and ``beta`` (N,)
    their GP weights: ``agents.gp.evaluate(points, beta, queries, ...)`` is h anywhere.
    ``solve_time_us`` is the wall time of the whole step. ``mode`` and ``event``: the
    ce-cbf policy's mode after the step and what changed it (:mod:`agents.policy`;
    empty for the variants without the policy, and ``event`` on steps it did not run).
    ``sense``: the circulation sense in use, +1 (theta_cir = +pi/2) or -1 (-pi/2): the
    policy's for ce-cbf, the fixed one for the other circulating variants; 0 for
    ``cbf-qp`` (no circulation).
    """

    variant: str
    status: str
    reason: str
    h: float
    grad_h: np.ndarray
    k_cir: float
    k_sts: float
    hold: bool
    u_nom: np.ndarray
    u: np.ndarray
    v: float
    omega: float
    n_points: int
    points: np.ndarray
    n_detected: int = 0
    n_invalid: int = 0
    u_cir: np.ndarray = field(default_factory=lambda: np.zeros(2))
    beta: np.ndarray = field(default_factory=lambda: np.zeros(0))
    qp_iterations: int = 0
    qp_solver: str = ""
    solve_time_us: float = 0.0
    mode: str = ""
    event: str = ""
    sense: int = 0


class _Steepest:
    """Stand-in QP answer: the input within the bounds that raises h fastest."""

    feasible = True
    iterations = 0
    solver = "steepest"

    def __init__(self, ux: float, uy: float) -> None:
        self.ux, self.uy = ux, uy


_NO_POINTS = np.zeros((0, 2))
_NO_BETA = np.zeros(0)


#: What the free-space or the obstacle branch of a step decided, positional (a tuple is
#: built in ~0.1 us, a dataclass in ~1.5 us, at 50 Hz per robot): u, status, h, grad,
#: k_cir, k_sts, u_cir, points, beta, iterations, solver, reason (None: the scan
#: reading's reason stands). Units m/s, rad; h dimensionless.
_Step = tuple

_NO_CIR = (0.0, 0.0)


class SafetyFilter:
    """The filter of one robot.

    Args:
        params: the parameter set (variant included).
        rays: number of LiDAR rays, equally spaced over a full turn.
        max_range: LiDAR range d_max (m); ranges at or beyond it are "no return".
        qp_backend: "osqp" (OSQP, exact solver where OSQP fails) or "exact"
            (see :mod:`agents.qp`).
        seed: this robot's own seed (:func:`agents.standstill.robot_seed` of its
            name), for the ce-cbf standstill coin; other variants ignore it.
    """

    def __init__(
        self,
        params: FilterParams,
        *,
        rays: int = 360,
        max_range: float = 0.5,
        qp_backend: str = "osqp",
        seed: int = 0,
    ) -> None:
        if not (isinstance(max_range, int | float) and math.isfinite(max_range) and max_range > 0):
            raise ValueError(f"max_range must be a finite positive length (m), got {max_range!r}")
        self.params = params
        self.spec = VARIANT_SPECS[params.variant]
        self.rays = rays
        self.max_range = float(max_range)
        self._table = RayTable(rays)
        self._qp = CbfQp(bound=params.input_bound, backend=qp_backend)
        self._gp = gp.LidarSafety(
            rays,
            min_distance=params.min_sample_distance,
            length_scale=params.length_scale,
            sigma_f=params.gp_sigma_f,
            sigma_y=params.gp_sigma_y,
            robot_radius=params.robot_radius,
        )
        self._b = params.b
        self.policy_config = params.policy
        self.policy = Policy(int(seed), self.policy_config)
        # the straight-way test's clearance (m): body radius plus margin
        self._reach = params.robot_radius + self.policy_config.sight_margin
        self._scan_window = params.scan_window  # 1: raw scans (the published algorithm)
        self._scan_reader = (
            FilteredScanReader(
                rays, max_range=self.max_range, body_radius=params.robot_radius,
                window=self._scan_window,
            )
            if self._scan_window > 1
            else None
        )  # fmt: skip
        self._origin = np.zeros(2)  # scan origin (m), reused buffer
        self._limited = params.limited
        self.seed = int(seed)
        self.reset()

    def reset(self) -> None:
        """Back to the initial state: no hold, d0 cleared, previous u zero, no warm start.

        The standstill coin's draw count restarts too: a reset filter repeats itself.
        """
        self.hold_state = HoldState()
        self.policy.reset()
        self._prev_u = (0.0, 0.0)
        # [age (s), world points (N, 2), beta (N,)] of recent GPs, oldest first
        self._past_gp: deque[list[Any]] = deque()
        self._prev_cmd = (0.0, 0.0)  # (v, omega) of the last step (m/s, rad/s)
        self._qp.reset()

    @property
    def hold(self) -> bool:
        """The hold flag after the last step."""
        return self.hold_state.hold

    def step(
        self,
        ranges: np.ndarray,
        pose: Sequence[float],
        goal: Sequence[float],
        scan_pose: Sequence[float] | None = None,
        dt: float | None = None,
    ) -> tuple[tuple[float, float], StepRecord]:
        """One filter step.

        Args:
            ranges: (rays,) LiDAR ranges (m), float32 or float64.
            pose: robot centre and heading ``(x, y, theta)`` (m, m, rad) now.
            goal: ``(gx, gy)`` (m).
            scan_pose: pose the scan was taken from (default: ``pose``); ray j points
                at ``scan_theta + j 2 pi / rays`` from its position.
            dt: time since the previous step (s), from the observations' stamps: the
                policy's timers count it. None or <= 0 (the first step after a reset,
                an open-loop replay): :data:`STEP_PERIOD`.
        Returns:
            ``((v, omega), record)``: unicycle command (m/s, rad/s), always finite.
        """
        t0 = time.perf_counter_ns()
        self._event = ""
        self._dt = dt if dt is not None and dt > 0.0 else STEP_PERIOD
        rec = self._step(ranges, pose, goal, scan_pose)
        if self.spec.policy:
            rec.mode, rec.event = self.policy.mode, self._event
            rec.sense = self.policy.state.sign
        elif self.spec.circulation:
            rec.sense = 1 if self.spec.theta_cir > 0.0 else -1
        rec.solve_time_us = (time.perf_counter_ns() - t0) * 1e-3
        return (rec.v, rec.omega), rec

    def step_si(
        self,
        ranges: np.ndarray,
        pose: Sequence[float],
        goal: Sequence[float],
        scan_pose: Sequence[float] | None = None,
    ) -> StepRecord:
        """Like :meth:`step`, returning only the record (SI input in ``record.u``)."""
        return self.step(ranges, pose, goal, scan_pose)[1]

    # ------------------------------------------------------------------------
    def _refuse(self, status: str, reason: str, n_invalid: int = 0) -> StepRecord:
        """The record of a refused step, whose command is a stop (v = omega = 0).

        The filter remembers that stop as its last input and command, so the next step's
        prediction shift, smoothness target and rate bands start from rest, as the robot
        does; the older GPs of the motion row age by this step's dt, so the next fall of h
        is a rate over the time really passed (:meth:`_step` ages them on every step), and
        the policy's clocks count it (:meth:`agents.policy.Policy.elapse`).
        """
        self._prev_u = (0.0, 0.0)
        self._prev_cmd = (0.0, 0.0)
        if self.spec.policy:
            self.policy.elapse(self._dt)
        return StepRecord(
            variant=self.params.variant,
            status=status,
            reason=reason,
            h=math.nan,
            grad_h=np.zeros(2),
            k_cir=math.nan,
            k_sts=math.nan,
            hold=self.hold_state.hold,
            u_nom=np.zeros(2),
            u=np.zeros(2),
            v=0.0,
            omega=0.0,
            n_points=0,
            points=_NO_POINTS,
            n_invalid=n_invalid,
        )

    def _published_hold_step(self, k_free: float, dist: float) -> float:
        """docs/algorithm.md section 7 (hold on/off by the variant): the k_cir to use."""
        spec, p = self.spec, self.params
        state = self.hold_state
        if spec.hold:
            state = release_hold(state, dist, hold_release=p.hold_release)
        if state.hold:
            k_cir = 1.0
        else:
            k_cir = k_free
            if spec.hold:
                state = start_hold(state, k_cir, dist, hold_threshold=p.hold_threshold)
        self.hold_state = state
        return k_cir

    def _policy_step(
        self,
        k_free: float,
        dist: float,
        unom: tuple[float, float],
        grad: tuple[float, float],
        robot: tuple[float, float],
        origin: tuple[float, float],
        goal: tuple[float, float],
    ) -> float:
        """The ce-cbf policy (:mod:`agents.direction`, :mod:`agents.standstill`): the
        k_cir to use; updates the policy, standstill and hold state.

        ``robot`` centre, scan ``origin`` and ``goal`` in m, world frame; the returns are
        those of this step's GP (:attr:`agents.gp.LidarSafety.returns`).
        """
        p = self.params
        policy = self.policy
        # The straight way to the goal, as far as the LiDAR sees it: tested with the goal
        # within range (is it in view?) and where the policy's answer can depend on it.
        goal_near = dist + self._reach <= self.max_range
        ahead = (
            goal_near
            or way_ahead_matters(
                policy.state, k_cir_free=k_free, goal_distance=dist, hold_threshold=p.hold_threshold
            )
        ) and way_is_clear(
            self._gp.returns,  # directions * ranges, relative to the scan origin
            complex(robot[0] - origin[0], robot[1] - origin[1]),
            complex(goal[0] - origin[0], goal[1] - origin[1]),
            clearance=self._reach,
            max_range=self.max_range,
            partial=True,
        )
        return self._run_policy(k_free, dist, unom, grad, robot, ahead)

    def _run_policy(
        self,
        k_free: float,
        dist: float,
        unom: tuple[float, float],
        grad: tuple[float, float],
        robot: tuple[float, float],
        way_ahead_clear: bool,
    ) -> float:
        """One step of the policy (:meth:`agents.policy.Policy.step`, its arguments as
        there; ``dist`` m, ``unom`` m/s, ``grad`` 1/m, ``robot`` m): keeps its event and
        the hold state, and returns the k_cir to use. The goal is in view when the way
        ahead is clear and the goal within LiDAR range, the robot's reach included."""
        p = self.params
        goal_in_view = way_ahead_clear and dist + self._reach <= self.max_range
        out = self.policy.step(
            k_cir_free=k_free,
            goal_distance=dist,
            unom=unom,
            grad=grad,
            robot=robot,
            dt=self._dt,
            hold_release=p.hold_release,
            hold_threshold=p.hold_threshold,
            goal_in_view=goal_in_view,
            way_ahead_clear=way_ahead_clear,
        )
        self._event = out.event
        state = self.policy.state
        if state.hold != self.hold_state.hold or state.d0 != self.hold_state.d0:
            self.hold_state = HoldState(state.hold, state.d0)  # ~0.4 us: only on a change
        return out.k_cir

    def _step(self, ranges, pose, goal, scan_pose) -> StepRecord:
        """One step (the public :meth:`step` times it): inputs read, then free space or the
        GP and the QP (docs/algorithm.md sections 1-7)."""
        p = self.params
        # the older GPs of the motion row age by this step's dt, whatever the step does
        # (a refused step too: the next fall of h is a rate over the time really passed)
        dt = self._dt
        for item in self._past_gp:
            item[0] += dt
        try:
            px, py, th = map(float, pose)
            gxg, gyg = map(float, goal)
            sx, sy, sth = (px, py, th) if scan_pose is None else map(float, scan_pose)
        except (TypeError, ValueError) as exc:
            return self._refuse("bad_input", f"pose, goal and scan_pose must be numbers: {exc}")
        # a finite sum has finite terms only: the test term by term runs only when the sum
        # is not finite (~0.2 us a step less)
        if not math.isfinite(px + py + th + gxg + gyg + sx + sy + sth) and not all(
            map(math.isfinite, (px, py, th, gxg, gyg, sx, sy, sth))
        ):
            return self._refuse("bad_input", "pose, goal or scan_pose is not finite")

        if self._scan_reader is not None:  # read_scan(median_filter_scan(...)), fused
            reading = self._scan_reader(ranges)
        else:
            reading = read_scan(ranges, rays=self.rays, max_range=self.max_range)
        if not reading.ok:
            return self._refuse("bad_scan", reading.reason, reading.n_invalid)

        cos_th = math.cos(th)
        sin_th = math.sin(th)
        lx = px + p.lookahead * cos_th
        ly = py + p.lookahead * sin_th
        if p.predict:  # where the point is once this command acts (FilterParams.predict)
            lx += self._prev_u[0] * p.predict
            ly += self._prev_u[1] * p.predict
        unom = nominal_input(lx, ly, gxg, gyg, p_gain=p.p_gain, speed_limit=p.speed_limit)
        if self._limited:
            self._speed_limits = self.speed_rows(cos_th, sin_th)
            self._limits = self.reachable_rows(cos_th, sin_th, speed=self._speed_limits)
        else:
            self._limits = self._speed_limits = None
        if len(reading.rays) == 0:
            self._past_gp.clear()
            if self.spec.policy:
                # Nothing in range: the policy's clocks still run, so a hold still ends by
                # a stall after stall * 2**escapes s (mechanism 4), and its release rules
                # apply with the way ahead clear; no hold starts (k_cir_free = 0: nothing
                # to go round). Before, a hold froze here: a robot that lost the wall it
                # followed held on far beyond the stall time (doorway s8, 30 s).
                dist = math.hypot(px - gxg, py - gyg)
                self._run_policy(0.0, dist, unom, (0.0, 0.0), (px, py), True)
            step = self._free_step(unom)
        else:
            # the heading's cos and sin above, or the scan's own
            rotation = (
                complex(cos_th, sin_th)
                if scan_pose is None
                else complex(math.cos(sth), math.sin(sth))
            )
            step = self._obstacle_step(
                reading, unom, (px, py), (lx, ly), (sx, sy, rotation), (gxg, gyg)
            )
            if isinstance(step, StepRecord):  # the GP of this scan is not finite
                return step
        (ux, uy), status, h, grad, k_cir, k_sts, u_cir, points, beta, its, solver, why = step
        self._prev_u = (ux, uy)
        v, omega = si_to_unicycle(ux, uy, th, p.lookahead)
        self._prev_cmd = (v, omega)
        # one (4, 2) array for the record's four vectors; from a flat tuple: ~0.25 us less
        # than from the nested one (NumPy's shape discovery)
        vectors = np.array(
            (grad[0], grad[1], unom[0], unom[1], ux, uy, u_cir[0], u_cir[1])
        ).reshape(4, 2)
        # positional: keyword construction of this 21-field record costs ~0.7 us a step
        return StepRecord(
            p.variant,
            status,
            why if why is not None else reading.reason,
            h,
            vectors[0],  # grad_h
            k_cir,
            k_sts,
            self.hold_state.hold,
            vectors[1],  # u_nom
            vectors[2],  # u
            v,
            omega,
            len(points),  # n_points
            points,
            len(reading.rays),  # n_detected
            reading.n_invalid,
            vectors[3],  # u_cir
            beta,
            its,
            solver,
        )

    def speed_rows(self, cos_th: float, sin_th: float) -> list[tuple[float, float, float]]:
        """``|omega| <= omega_max`` and ``|v| <= v_max`` as QP rows ``a . u >= b`` in u
        (m/s) at heading ``(cos theta, sin theta)``: ``|n . u| <= l omega_max`` and
        ``|t . u| <= v_max``, ``n = (-sin, cos)``, ``t = (cos, sin)``; none for a limit
        of 0. Always met by u = 0."""
        rows = []
        w = self.params.omega_max
        if w:
            b = -self.params.lookahead * w
            rows += [(-sin_th, cos_th, b), (sin_th, -cos_th, b)]
        v = self.params.v_max
        if v:
            rows += [(cos_th, sin_th, -v), (-cos_th, -sin_th, -v)]
        return rows

    def reachable_rows(
        self, cos_th: float, sin_th: float, *, speed: list[tuple[float, float, float]] | None = None
    ) -> list[tuple[float, float, float]]:
        """The actuator limits of the parameters as QP rows ``a . u >= b`` in the SI input
        u (m/s) at heading ``(cos theta, sin theta)``: the commands the robot can drive
        next, given the previous command ``(v0, omega0)`` and this step's dt.

        Through the look-ahead map (:mod:`agents.unicycle`) ``v = t . u`` and
        ``l omega = n . u`` with ``t = (cos, sin)`` and ``n = (-sin, cos)``, so the limits
        are two bands, both linear in u:
        ``max(-omega_max, omega0 - alpha_max dt) <= n . u / l <= min(omega_max, omega0 +
        alpha_max dt)`` and ``max(-v_max, v0 - accel_max dt) <= t . u <= min(v_max, v0 +
        accel_max dt)`` (a limit of 0 is no limit). Should the rate bands not meet the
        input box (the previous command, turned with the robot, lies outside the
        axis-aligned box), only the speed limits are kept (:meth:`speed_rows`; ``speed``,
        when given, is that list and is returned as it is), which u = 0 always meets.
        The QP keeps the rate bands while they leave it an answer that meets the CBF and
        circulation rows (status ``"solved_past_rate_limits"`` when it does not), and
        :meth:`speed_rows` always (:meth:`_solve`).
        """
        p = self.params
        ell = p.lookahead
        v0, w0 = self._prev_cmd
        dt = self._dt
        tx, ty, nx, ny = cos_th, sin_th, -sin_th, cos_th
        speed = self.speed_rows(cos_th, sin_th) if speed is None else speed
        if not (p.alpha_max or p.accel_max):
            return speed

        def band(ax, ay, x0, rate, limit):
            """Rows of ``x0 - rate dt <= a . u <= x0 + rate dt`` inside ``|a . u| <= limit``
            (0 = none); just the limit's rows if those do not meet (x0 beyond it)."""
            lo, hi = -math.inf, math.inf
            if rate:
                lo, hi = x0 - rate * dt, x0 + rate * dt
            if limit:
                lo, hi = max(lo, -limit), min(hi, limit)
                if lo > hi:
                    lo, hi = -limit, limit
            out = []
            if lo > -math.inf:
                out.append((ax, ay, lo))
            if hi < math.inf:
                out.append((-ax, -ay, -hi))
            return out

        rows = band(nx, ny, ell * w0, ell * p.alpha_max, ell * p.omega_max)
        rows += band(tx, ty, v0, p.accel_max, p.v_max)
        b = self._qp.bound
        # the previous command at this heading meets the rate bands: inside the box, done
        w0c = w0 if not p.omega_max else min(max(w0, -p.omega_max), p.omega_max)
        v0c = v0 if not p.v_max else min(max(v0, -p.v_max), p.v_max)
        ux, uy = v0c * tx + ell * w0c * nx, v0c * ty + ell * w0c * ny
        if (abs(ux) <= b and abs(uy) <= b) or best_along((0.0, 0.0), rows, box=b) is not None:
            return rows
        return speed

    def _target(self, unom: tuple[float, float]) -> tuple[float, float]:
        """The point the QP projects (m/s): u_nom, or for ce-cbf with ``smooth`` > 0 s
        the minimiser of its cost ``|u - u_nom|^2 + w |u - u_prev|^2``, ``w = smooth /
        dt``, which is ``(u_nom + w u_prev) / (1 + w)``: that cost is ``(1 + w) |u -
        target|^2`` plus a constant, so the QP keeps its rows, and with them its
        guarantees, and only its objective changes."""
        tau = self.policy_config.smooth
        if not self.spec.policy or tau <= 0.0:
            return unom
        w = tau / self._dt
        px, py = self._prev_u
        return ((unom[0] + w * px) / (1.0 + w), (unom[1] + w * py) / (1.0 + w))

    def _free_step(self, unom: tuple[float, float]) -> _Step:
        """Nothing detected: no map constraint; the input bounds still hold (the
        QP's answer with the bounds only: its target clipped)."""
        bnd = self._qp.bound
        tx, ty = self._target(unom)
        u = (min(max(tx, -bnd), bnd), min(max(ty, -bnd), bnd))
        if self._limits:
            u = solve_exact((tx, ty), self._limits, box=bnd) or u
        k_sts = -self.params.speed_limit
        return (
            u,
            "no_obstacle",
            1.0,
            _NO_CIR,
            -1.0,
            k_sts,
            _NO_CIR,
            _NO_POINTS,
            _NO_BETA,
            0,
            "",
            None,
        )

    def _obstacle_step(self, reading, unom, robot, look, scan, goal) -> _Step | StepRecord:
        """Returns in range: the GP's h and grad h at the look-ahead point ``look``, the
        circulation (by the variant's rule) and the QP. ``robot`` is the centre (m),
        ``scan`` the scan origin and heading ``(x, y, cos + i sin)`` (m, m, unit complex)."""
        p, spec = self.params, self.spec
        px, py = robot
        sx, sy, rotation = scan
        directions = self._table.unit[reading.rays]
        directions *= rotation
        local = self._gp.from_rays(directions, reading.ranges, look[0] - sx, look[1] - sy)
        h = local.h
        ghx, ghy = local.grad
        if not (math.isfinite(h) and math.isfinite(ghx) and math.isfinite(ghy)):
            return self._refuse("bad_scan", "the GP of this scan is not finite")
        origin = self._origin
        origin[0] = sx
        origin[1] = sy
        points = local.points + origin
        # the obstacles' own motion (ce-cbf, ``motion`` > 0): how fast h at this look-ahead
        # point fell (1/s) since the newest GP at least MOTION_WINDOW s old
        h_row = h
        if p.motion and spec.policy:
            past = self._past_gp  # aged by this step's dt in _step
            while len(past) > 1 and past[1][0] >= MOTION_WINDOW - 1e-9:
                past.popleft()  # the newest GP at least MOTION_WINDOW s old stays first
            if past:
                age, old_points, old_beta = past[0]
                fall = (h - self._gp.value_at(old_points, old_beta, *look)) / age
                if fall < 0.0:
                    h_row = h + p.motion * fall
            past.append([0.0, points, local.beta])

        unx, uny = unom
        dist = math.hypot(px - goal[0], py - goal[1])
        k_free = circulation_coefficient(unx, uny, ghx, ghy, h, a=p.a, h_c0=p.h_c0, b=self._b)
        if spec.policy:
            k_cir = self._policy_step(k_free, dist, unom, (ghx, ghy), (px, py), (sx, sy), goal)
            theta_cir = self.policy.state.sign * (math.pi / 2.0)
        else:
            k_cir = self._published_hold_step(k_free, dist)
            theta_cir = spec.theta_cir
        k_sts = status_bound(k_cir, k_abs=p.k_abs, speed_limit=p.speed_limit)

        u_cir, cir = _NO_CIR, None
        if spec.circulation and (ghx != 0.0 or ghy != 0.0):
            u_cir = cir = circulation_direction(ghx, ghy, theta_cir)
        res, status, iterations, solver = self._solve(
            self._target(unom), (ghx, ghy), h_row, cir, k_sts
        )
        reason = None
        if res.feasible:
            u = (res.ux, res.uy)
        else:
            u = self._prev_u
            status = "infeasible_kept_previous"
            reason = res.status + (f"; {reading.reason}" if reading.reason else "")
        grad = (ghx, ghy)
        return (
            u,
            status,
            h,
            grad,
            k_cir,
            k_sts,
            u_cir,
            points,
            local.beta,
            iterations,
            solver,
            reason,
        )

    def _solve(self, unom, grad, h, cir, k_sts) -> tuple[Any, str, int, str]:
        """The QP, and for ce-cbf its fallbacks: ``(answer, status, iterations, solver of
        the first solve)``.

        Safety before circulation: an infeasible QP is solved again without its
        circulation row. With the CBF row alone still infeasible (h too far below c for
        the input box), the input closest to the previous step's input that raises h at
        a fraction of the fastest rate the box allows (the previous input itself when it
        does); if even that fails numerically, the input that raises h fastest.
        """
        p = self.params
        ghx, ghy = grad
        lim = self._limits
        res = self._qp.solve(unom, grad, p.offset - h, cir, k_sts, lim)
        iterations, solver = res.iterations, res.solver
        if res.feasible or not self.spec.policy:
            return res, "solved", iterations, solver
        # The rate bands give way before the circulation row, and both before safety.
        tiers = [(lim, "solved")]
        if lim is not self._speed_limits:
            tiers.append((self._speed_limits, "solved_past_rate_limits"))
        for rows, status in tiers:
            if rows is not lim:
                res = self._qp.solve(unom, grad, p.offset - h, cir, k_sts, rows or None)
                if res.feasible:
                    return res, status, iterations, solver
            if rows and cir is not None:
                # Within the actuator limits the circulation row may ask for more than the
                # robot can turn (k_sts = k_abs sideways needs omega = k_abs / l):
                # circulate as fast as the limits and the CBF row allow, not at all.
                most = best_along(cir, [*rows, (ghx, ghy, p.offset - h)], box=self._qp.bound)
                if most is not None:
                    reach = cir[0] * most[0] + cir[1] * most[1] - 1e-6
                    if 0.0 < reach < k_sts:
                        res = self._qp.solve(unom, grad, p.offset - h, cir, reach, rows)
                        if res.feasible:
                            return res, status, iterations, solver
        lim = self._speed_limits or None
        res = self._qp.solve(unom, grad, p.offset - h, None, k_sts, lim)
        iterations += res.iterations
        if res.feasible:
            return res, "solved_without_circulation", iterations, solver
        bnd = self._qp.bound
        rate = self.policy_config.climb * bnd * (abs(ghx) + abs(ghy))
        # From the previous input, not u_nom: it is kept while it raises h at that rate
        # (the published answer, where it is safe), and otherwise changed as little as
        # that rate needs. Projecting u_nom instead swung the answer from side to side
        # as grad h wobbled about -u_nom: 32 % of swap-16 s1's |d omega| (1.9 rad/s per
        # climb step; docs/filter-history.md, "Issue 13: where |d omega| comes from").
        # (With grad h exactly 0 no input changes h: u_nom, as before, so that rest is
        # never kept there. Otherwise rate > 0 and the answer is never 0: it moves at least
        # climb * bound, 0.05 m/s.)
        res = self._qp.solve(self._prev_u if rate > 0.0 else unom, grad, rate, None, k_sts, lim)
        iterations += res.iterations
        if res.feasible:
            return res, "climb", iterations, solver
        if lim:  # within the actuator limits, the input that raises h fastest
            best = best_along(grad, lim, box=bnd)
            if best is not None:
                return _Steepest(*best), "steepest_ascent", iterations, solver
        steepest = _Steepest(math.copysign(bnd, ghx), math.copysign(bnd, ghy))
        return steepest, "steepest_ascent", iterations, solver
