"""The filter's parameter set: one typed, validated, immutable record.

Names are the ones scenario files use. Defaults are the multi-robot set of
docs/algorithm.md section 9 (the testbed's main use); :meth:`FilterParams.preset`
gives the two published sets by name.

Units: lengths in m, speeds in m/s, angles in rad; ``a`` and the GP
``gp_sigma_f``/``gp_sigma_y`` are dimensionless (h is dimensionless too).
"""

from __future__ import annotations

import dataclasses
import math
import numbers
from collections.abc import Mapping
from dataclasses import dataclass
from typing import Any

from agents.direction import DEFAULT_CONFIG as _POLICY
from agents.direction import PolicyConfig
from schemas.robot import LOOKAHEAD, ROBOT_RADIUS

#: Filter variants, selected by name (see :mod:`agents.filter`).
VARIANTS: tuple[str, ...] = ("cbf-qp", "circulation", "ce-cbf-paper", "ce-cbf")

#: Margin the published code keeps below every speed limit (m/s).
LIMIT_MARGIN = 1e-7

_SPEED = 0.2 * math.sqrt(2.0)

#: ``scan_median = 0`` means this window per variant (1 = no outlier rejection): only
#: the default ``ce-cbf`` filters scans; ``ce-cbf-paper`` stays the published algorithm.
DEFAULT_SCAN_MEDIAN: dict[str, int] = {"ce-cbf": 5}

#: ``gp_length_scale = 0`` means this ell (m) per variant: the published 0.18 m of the
#: multi-robot set, except ``ce-cbf``'s 0.14 m (the paper's static-scene value). A shorter
#: ell opens narrower gaps: on the level h = c where the CBF row stops the look-ahead
#: point, a gap between two robots is closed below 0.615 m at 0.18 m, 0.475 m at 0.14 m
#: (``python -m tests.gp_gaps``; docs/filter-history.md, "Issue 13: gaps the GP closes").
DEFAULT_LENGTH_SCALE: dict[str, float] = {"ce-cbf": 0.14}
#: ell (m) of the published multi-robot set: every other variant's default.
PUBLISHED_LENGTH_SCALE = 0.18


class ParamError(ValueError):
    """A parameter is unknown or outside its allowed range; the message names both."""


@dataclass(frozen=True)
class FilterParams:
    """Every tunable number of the filter.

    Attributes:
        variant: one of :data:`VARIANTS`.
        speed_limit: u_m, 2-norm limit of the nominal SI input (m/s); the input
            bounds are ``|u_x|, |u_y| <= u_m/sqrt(2) - 1e-7``.
        k_abs: magnitude forced along the circulation direction when fully
            active (m/s), in ``(0, speed_limit/sqrt(2)]``.
        gp_length_scale: ell, kernel length scale (m); 0 = the variant's default
            (:data:`DEFAULT_LENGTH_SCALE`; :attr:`length_scale` gives the ell in use).
        gp_sigma_f: kernel amplitude.
        gp_sigma_y: observation noise added to the training diagonal.
        offset: c, robustness offset of the CBF row.
        h_c0: proximity threshold h_c^0 of the circulation coefficient.
        a: steepness of the circulation coefficient's sigmoid.
        psi_1: angle (rad) that fixes the lower clip b of h in the coefficient.
        hold_release: eps_d (m): the hold ends once the robot is this much
            closer to its goal than where the hold began.
        hold_threshold: 1 - eps_c: k_cir above it starts a hold.
        min_sample_distance: d_min (m) of the greedy thinning.
        robot_radius: r (m), subtracted from the GP value.
        lookahead: l (m), distance of the look-ahead point ahead of the centre.
        p_gain: P of the nominal controller (1/s).
        motion: ``ce-cbf`` only: weight of the obstacles' own motion in the CBF row (-);
            where h at the look-ahead point fell since the previous scan's GP, at rate
            ``dh/dt`` (1/s), the row asks ``grad h . u >= c - h - motion dh/dt``
            (:mod:`agents.filter`, over :data:`agents.filter.MOTION_WINDOW`); 1 (the
            default) = the time-varying CBF condition ``dh/dt + grad h . u >= c - h``
            where the obstacles approach; 0 = static obstacles, as published.
        v_max, omega_max, accel_max, alpha_max: the robot's own actuator limits (m/s,
            rad/s, m/s^2, rad/s^2; 0 = none, the default): the QP keeps the command
            within ``|v| <= v_max`` and ``|omega| <= omega_max``, and within
            ``accel_max dt`` and ``alpha_max dt`` of the previous command while safety
            and circulation allow, so that what it commands is what the robot can drive
            (:meth:`agents.filter.SafetyFilter.reachable_rows`).
        predict: how far ahead (s) the filter looks along its previous input: the GP, the
            CBF row and the nominal input are taken at the look-ahead point moved by the
            previous SI input times ``predict``, where the point will be when the new
            command reaches the wheels and they follow it. 0 (the default) = at the
            measured pose, as published; robots with an actuator model are told its
            :attr:`schemas.actuator.ActuatorConfig.response_time`.
        scan_median: LiDAR outlier rejection (:mod:`agents.scan_filter`), an int:
            ``0`` = the variant's default (:data:`DEFAULT_SCAN_MEDIAN`), ``1`` = off
            (the published algorithm), odd ``k >= 3`` = returns inside the robot
            dropped and a circular median over ``k`` rays.
        tie, stall, progress, release_fraction, sight_margin, climb, still_distance,
            still_time, yield_time, still_goal_tolerance, smooth, hold_dwell, resume_time,
            retreat: the
            ``ce-cbf`` policy's
            numbers (:class:`agents.direction.PolicyConfig`, which holds their
            defaults and meaning; :attr:`policy`); the other variants ignore them.
    """

    variant: str = "ce-cbf"
    speed_limit: float = _SPEED
    k_abs: float = 0.7 * _SPEED / math.sqrt(2.0)
    gp_length_scale: float = 0.0
    gp_sigma_f: float = 1.0
    gp_sigma_y: float = 0.01
    offset: float = 0.4
    h_c0: float = 0.9
    a: float = 30.0
    psi_1: float = math.pi / 8.0
    hold_release: float = 0.3
    hold_threshold: float = 0.99
    min_sample_distance: float = 0.05
    robot_radius: float = ROBOT_RADIUS
    lookahead: float = LOOKAHEAD
    p_gain: float = 1.0
    motion: float = 1.0
    v_max: float = 0.0
    omega_max: float = 0.0
    accel_max: float = 0.0
    alpha_max: float = 0.0
    predict: float = 0.0
    scan_median: int = 0
    tie: float = _POLICY.tie
    stall: float = _POLICY.stall
    progress: float = _POLICY.progress
    release_fraction: float = _POLICY.release_fraction
    sight_margin: float = _POLICY.sight_margin
    climb: float = _POLICY.climb
    still_distance: float = _POLICY.still_distance
    still_time: float = _POLICY.still_time
    yield_time: float = _POLICY.yield_time
    still_goal_tolerance: float = _POLICY.still_goal_tolerance
    smooth: float = _POLICY.smooth
    hold_dwell: float = _POLICY.hold_dwell
    resume_time: float = _POLICY.resume_time
    retreat: float = _POLICY.retreat

    def __post_init__(self) -> None:
        _validate(self)

    # ---- derived quantities -------------------------------------------------
    @property
    def policy(self) -> PolicyConfig:
        """The ``ce-cbf`` policy's numbers as a :class:`agents.direction.PolicyConfig`."""
        return PolicyConfig(**{k: getattr(self, k) for k in _POLICY_KEYS})

    @property
    def inf_norm_bound(self) -> float:
        """u_m / sqrt(2) (m/s): the published per-axis bound before the margin."""
        return self.speed_limit / math.sqrt(2.0)

    @property
    def input_bound(self) -> float:
        """Per-axis bound the QP enforces, ``u_m/sqrt(2) - 1e-7`` (m/s)."""
        return self.inf_norm_bound - LIMIT_MARGIN

    @property
    def length_scale(self) -> float:
        """ell (m) this variant uses: ``gp_length_scale``, or the variant's default if 0."""
        if self.gp_length_scale:
            return self.gp_length_scale
        return DEFAULT_LENGTH_SCALE.get(self.variant, PUBLISHED_LENGTH_SCALE)

    @property
    def limited(self) -> bool:
        """Whether any actuator limit (``v_max``, ``omega_max``, ``accel_max``,
        ``alpha_max``) is set."""
        return bool(self.v_max or self.omega_max or self.accel_max or self.alpha_max)

    @property
    def scan_window(self) -> int:
        """Median window (rays) this variant uses: ``scan_median``, or its default if 0."""
        if self.scan_median:
            return self.scan_median
        return DEFAULT_SCAN_MEDIAN.get(self.variant, 1)

    @property
    def b(self) -> float:
        """Lower clip of h in the circulation coefficient: cos(psi_1)/(1/h_c0 + 3.66/a)."""
        return math.cos(self.psi_1) / (1.0 / self.h_c0 + 3.66 / self.a)

    # ---- construction -------------------------------------------------------
    @classmethod
    def from_mapping(
        cls, values: Mapping[str, Any], *, base: FilterParams | None = None
    ) -> FilterParams:
        """Return ``base`` (default: the defaults) with ``values`` applied, validated.

        Raises:
            ParamError: a key is not a parameter name, or a value is of the wrong
                type or out of range; the message names it and what is allowed.
        """
        base = cls() if base is None else base
        names = {f.name for f in dataclasses.fields(cls) if f.init}
        unknown = sorted(set(values) - names)
        if unknown:
            raise ParamError(
                f"unknown filter parameter(s) {', '.join(map(repr, unknown))}; "
                f"allowed: {', '.join(sorted(names))}"
            )
        return dataclasses.replace(base, **dict(values))

    @classmethod
    def preset(cls, name: str, **overrides: Any) -> FilterParams:
        """One of the published parameter sets (docs/algorithm.md section 9).

        ``"static"``: nonconvex trap (k_abs = u_m/sqrt 2, ell 0.14, offset 0.3,
        h_c0 0.8). ``"moving"``: four-robot swap (the defaults).
        """
        try:
            values = PRESETS[name]
        except KeyError:
            raise ParamError(
                f"unknown preset {name!r}; allowed: {', '.join(sorted(PRESETS))}"
            ) from None
        return cls.from_mapping({**values, **overrides})

    def to_dict(self) -> dict[str, Any]:
        """Every parameter by name (JSON-ready; inverse of :meth:`from_mapping`)."""
        return {f.name: getattr(self, f.name) for f in dataclasses.fields(self) if f.init}


PRESETS: dict[str, dict[str, Any]] = {
    "static": {
        "k_abs": _SPEED / math.sqrt(2.0),
        "gp_length_scale": 0.14,
        "offset": 0.3,
        "h_c0": 0.8,
    },
    "moving": {},
}

#: name -> (low, high, low inclusive, high inclusive); high may be a callable of the params.
_RANGES: dict[str, tuple[float, Any, bool, bool]] = {
    "speed_limit": (0.0, math.inf, False, False),
    "gp_length_scale": (0.0, math.inf, True, False),
    "gp_sigma_f": (0.0, math.inf, False, False),
    "gp_sigma_y": (0.0, math.inf, False, False),
    "offset": (0.0, math.inf, True, False),
    "h_c0": (0.0, 1.0, False, True),
    "a": (0.0, math.inf, False, False),
    "psi_1": (0.0, math.pi / 2.0, False, False),
    "hold_release": (0.0, math.inf, True, False),
    "hold_threshold": (0.0, 1.0, False, False),
    "min_sample_distance": (0.0, math.inf, True, False),
    "robot_radius": (0.0, math.inf, True, False),
    "lookahead": (0.0, math.inf, False, False),
    "p_gain": (0.0, math.inf, False, False),
    "motion": (0.0, math.inf, True, False),
    "v_max": (0.0, math.inf, True, False),
    "omega_max": (0.0, math.inf, True, False),
    "accel_max": (0.0, math.inf, True, False),
    "alpha_max": (0.0, math.inf, True, False),
    "predict": (0.0, math.inf, True, False),
    "tie": (0.0, 1.0, True, True),
    "stall": (0.0, math.inf, False, False),
    "progress": (0.0, math.inf, True, False),
    "release_fraction": (0.0, 1.0, True, True),
    "sight_margin": (0.0, math.inf, True, False),
    "climb": (0.0, 1.0, False, True),
    "still_distance": (0.0, math.inf, True, False),
    "still_time": (0.0, math.inf, False, False),
    "yield_time": (0.0, math.inf, False, False),
    "still_goal_tolerance": (0.0, math.inf, True, False),
    "smooth": (0.0, math.inf, True, False),
    "hold_dwell": (0.0, math.inf, True, False),
    "resume_time": (0.0, math.inf, True, False),
    "retreat": (0.0, math.inf, True, False),
}
#: The fields of FilterParams that make its :attr:`FilterParams.policy`.
_POLICY_KEYS: tuple[str, ...] = tuple(f.name for f in dataclasses.fields(PolicyConfig))


def _interval(lo: float, hi: float, lo_in: bool, hi_in: bool) -> str:
    return f"{'[' if lo_in else '('}{lo:g}, {hi:g}{']' if hi_in else ')'}"


def _validate(p: FilterParams) -> None:
    if not isinstance(p.variant, str) or p.variant not in VARIANTS:
        raise ParamError(f"variant must be one of {', '.join(VARIANTS)}; got {p.variant!r}")
    w = p.scan_median
    if not (isinstance(w, int) and not isinstance(w, bool) and w >= 0) or (w > 1 and w % 2 == 0):
        raise ParamError(
            "scan_median must be 0 (variant default), 1 (off) or an odd number of rays >= 3; "
            f"got {w!r}"
        )
    object.__setattr__(p, "scan_median", int(w))
    numbers = dict(_RANGES)
    numbers["k_abs"] = (0.0, None, False, True)
    for name, (lo, hi, lo_in, hi_in) in numbers.items():
        value = getattr(p, name)
        if name == "k_abs":
            hi = p.speed_limit / math.sqrt(2.0) if _is_real(p.speed_limit) else math.inf
        allowed = _interval(lo, hi, lo_in, hi_in)
        if name == "k_abs":
            allowed += " (upper end: speed_limit/sqrt(2))"
        if not _is_real(value):
            raise ParamError(f"{name} must be a finite number in {allowed}; got {value!r}")
        value = float(value)
        ok_lo = value >= lo if lo_in else value > lo
        ok_hi = value <= hi * (1 + 1e-12) if hi_in else value < hi
        if not (ok_lo and ok_hi):
            raise ParamError(f"{name} must be in {allowed}; got {value!r}")
        object.__setattr__(p, name, value)


def _is_real(value: Any) -> bool:
    return (
        isinstance(value, numbers.Real)
        and not isinstance(value, bool)
        and math.isfinite(float(value))
    )
