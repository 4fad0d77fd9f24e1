"""The four built-in controllers: :class:`agents.filter.SafetyFilter` behind the
:class:`agents.controller.Controller` API.

``cbf-qp``, ``circulation``, ``ce-cbf-paper`` and ``ce-cbf`` (the default) differ only in
the filter variant (docs/algorithm.md; README, "Filter parameters"). Their keyword
parameters are the fields of :class:`agents.params.FilterParams` except ``variant``,
validated there (an out-of-range value names the parameter and its allowed range).
``robot_radius`` and ``lookahead`` must be the robots' own (:mod:`schemas.robot`): the
world simulates those bodies and judges arrival at that look-ahead point.

>>> from agents.controller import Observation
>>> c = CeCbf(k_abs=0.1)
>>> c.reset(seed=0)
>>> cmd = c.step(Observation.example())
>>> round(cmd.v, 3), cmd.status  # from rest: the smoothness term's lag (smooth 0.2 s)
(0.026, 'no_obstacle')
>>> round(CeCbf(k_abs=0.1, smooth=0.0).step(Observation.example()).v, 3)  # the published cost
0.2
"""

from __future__ import annotations

import dataclasses
import math
from typing import Any, ClassVar

import numpy as np

from agents.controller import Command, Observation
from agents.filter import VARIANT_SPECS, SafetyFilter, StepRecord
from agents.params import FilterParams
from schemas.robot import LOOKAHEAD, ROBOT_RADIUS


class FilterController:
    """A :class:`SafetyFilter` of the variant :attr:`variant`, built for the scan it sees.

    The filter is made at the first step (it needs the scan's ray count and range) and
    made again should those change.
    """

    variant: ClassVar[str] = "ce-cbf"

    def __init__(self, **params: Any) -> None:
        self.params = FilterParams.from_mapping({**params, "variant": self.variant})
        for name, body in (("robot_radius", ROBOT_RADIUS), ("lookahead", LOOKAHEAD)):
            given = getattr(self.params, name)
            if abs(given - body) > 1e-12:
                raise ValueError(
                    f"{name} = {given:g} m differs from the robots' {body:g} m "
                    f"(schemas/robot.py), which the world simulates and judges arrival by; "
                    f"leave {name} out"
                )
        self._filter: SafetyFilter | None = None
        self._seed = 0
        self._circulation_row = VARIANT_SPECS[self.variant].circulation

    @classmethod
    def parameters(cls) -> dict[str, Any]:
        """Accepted keyword parameters and their defaults (those of :class:`FilterParams`)."""
        defaults = FilterParams()
        return {
            f.name: getattr(defaults, f.name)
            for f in dataclasses.fields(FilterParams)
            if f.init and f.name != "variant"
        }

    @property
    def filter(self) -> SafetyFilter | None:
        """The filter in use (None before the first step)."""
        return self._filter

    def reset(self, *, seed: int) -> None:
        self._seed = int(seed)
        if self._filter is not None:
            self._filter.seed = self._seed
            self._filter.reset()

    def _filter_for(self, rays: int, range_max: float) -> SafetyFilter:
        f = self._filter
        if f is None or f.rays != rays or f.max_range != range_max:
            f = self._filter = SafetyFilter(
                self.params, rays=rays, max_range=range_max, seed=self._seed
            )
        return f

    def step(self, obs: Observation) -> Command:
        f = self._filter_for(int(obs.ranges.shape[0]), float(obs.range_max))
        # dt from the stamps, to the nanosecond they carry (0.02 s reads 0.02 exactly)
        dt = round(float(obs.dt), 9)
        _, rec = f.step(obs.ranges, obs.pose, obs.goal, scan_pose=obs.scan_pose, dt=dt)
        return self.command(rec)

    def command(self, rec: StepRecord) -> Command:
        """The :class:`Command` of one filter step (k_sts NaN without a circulation row)."""
        return Command(
            v=rec.v,
            omega=rec.omega,
            h=rec.h,
            grad_h=rec.grad_h,
            k_cir=rec.k_cir,
            k_sts=rec.k_sts if self._circulation_row else math.nan,
            hold=rec.hold,
            u=rec.u,
            u_nom=rec.u_nom,
            points=rec.points if rec.points.size else _NO_POINTS,
            status=rec.status,
            reason=rec.reason,
            mode=rec.mode,
            sense=rec.sense,
            event=rec.event,
        )


_NO_POINTS = np.zeros((0, 2))


class CbfQp(FilterController):
    """The standard CBF-QP with input bounds: no circulation (deadlocks)."""

    variant = "cbf-qp"


class Circulation(FilterController):
    """CBF-QP plus the circulation row, without the hold."""

    variant = "circulation"


class CeCbfPaper(FilterController):
    """The published IB-CE-CBFQP: fixed +pi/2 circulation with the published hold rule."""

    variant = "ce-cbf-paper"


class CeCbf(FilterController):
    """The default: the published filter plus the ce-cbf policy (docs/filter.md)."""

    variant = "ce-cbf"


#: name -> class of the built-in controllers, the default first.
BUILTINS: dict[str, type[FilterController]] = {
    c.variant: c for c in (CeCbf, CeCbfPaper, Circulation, CbfQp)
}
