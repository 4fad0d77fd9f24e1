"""Actuator limits of the simulated robots: what a commanded ``(v, omega)`` becomes.

A scenario's ``[actuator]`` table sets the model of every robot, and a robot's own
``actuator`` table (in its ``[[robots]]`` entry) overrides it key by key::

    [actuator]
    model = "turtlebot3-burger"     # a preset of ACTUATOR_MODELS (default "ideal")
    latency = 0.04                  # any key overrides the preset's value

    [[robots]]
    name = "tb0"
    actuator = { accel_max = 1.0 }  # this robot only

Keys (:class:`ActuatorConfig`): ``v_max`` (m/s) and ``omega_max`` (rad/s), the largest
|v| and |omega| the robot drives; ``accel_max`` (m/s^2) and ``alpha_max`` (rad/s^2),
the largest change of v and omega per second; ``latency`` (s, a whole multiple of
``dt``), how long a command takes to reach the wheels. A robot's table with a ``model``
starts from that preset instead of the scenario's.

Each tick :class:`world.actuator.Actuators` takes the commands the world received, delays them by
the latency (zero before the first arrives), clamps them to the speed limits and moves
the velocity the robot drives toward them by at most ``accel_max dt`` and
``alpha_max dt``. The ``ideal`` model (every limit infinite, no latency) applies the
commands as they are: it is the default, and what the paper's results use.
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import dataclass
from typing import Any

#: The keys of an actuator table.
ACTUATOR_KEYS: tuple[str, ...] = (
    "model",
    "v_max",
    "omega_max",
    "accel_max",
    "alpha_max",
    "latency",
)

_INF = math.inf

#: Named actuator models for ``model``: the values they set (m/s, rad/s, m/s^2, rad/s^2, s).
#:
#: ``turtlebot3-burger``: ROBOTIS TurtleBot3 Burger. Speeds from its published
#: specifications (e-Manual, "Specifications": maximum translational velocity
#: 0.22 m/s, maximum rotational velocity 2.84 rad/s = 162.72 deg/s). ROBOTIS publishes
#: no acceleration of the base: the accelerations are the limits ROBOTIS' own Nav2
#: configuration for the Burger gives its local planner (``turtlebot3_navigation2/
#: param/burger.yaml``, DWB ``acc_lim_x: 2.5``, ``decel_lim_x: -2.5``,
#: ``acc_lim_theta: 3.2``; later releases raise ``acc_lim_x`` to 3.0), i.e. what the
#: Burger's own navigation stack commands, not a measurement of the motors. The
#: latency of 0.04 s (two 20 ms ticks: one serial/USB hop to the OpenCR board and
#: one motor-control cycle) is an assumption, not a published figure.
ACTUATOR_MODELS: dict[str, dict[str, float]] = {
    "ideal": {
        "v_max": _INF,
        "omega_max": _INF,
        "accel_max": _INF,
        "alpha_max": _INF,
        "latency": 0.0,
    },
    "turtlebot3-burger": {
        "v_max": 0.22,
        "omega_max": 2.84,
        "accel_max": 2.5,
        "alpha_max": 3.2,
        "latency": 0.04,
    },
}


@dataclass(frozen=True)
class ActuatorConfig:
    """One robot's actuator model (see the module docstring); the default is ideal.

    Attributes:
        model: the :data:`ACTUATOR_MODELS` preset the values not given came from.
        v_max: largest |v| (m/s), > 0 (``inf``: none).
        omega_max: largest |omega| (rad/s), > 0.
        accel_max: largest |dv/dt| (m/s^2), > 0.
        alpha_max: largest |d omega/dt| (rad/s^2), > 0.
        latency: command delay (s), >= 0, a whole multiple of the scenario's ``dt``.
    """

    model: str = "ideal"
    v_max: float = _INF
    omega_max: float = _INF
    accel_max: float = _INF
    alpha_max: float = _INF
    latency: float = 0.0

    @property
    def ideal(self) -> bool:
        """Whether commands pass unchanged (no limit, no latency)."""
        limits = (self.v_max, self.omega_max, self.accel_max, self.alpha_max)
        return all(math.isinf(x) for x in limits) and self.latency == 0.0

    @property
    def response_time(self) -> float:
        """How long (s) a command takes to be driven in full: the latency, plus the time
        the acceleration limit takes from standstill to ``v_max`` (none without either).

        >>> burger = ActuatorConfig(**ACTUATOR_MODELS["turtlebot3-burger"])
        >>> round(burger.response_time, 3)  # 0.04 s + 0.22 / 2.5 s
        0.128
        >>> ActuatorConfig().response_time
        0.0
        """
        ramp = self.v_max / self.accel_max if math.isfinite(self.v_max + self.accel_max) else 0.0
        return self.latency + ramp


class ActuatorError(ValueError):
    """An actuator table is wrong; ``errors`` holds ``(key, message)`` pairs."""

    def __init__(self, errors: list[tuple[str, str]]) -> None:
        super().__init__("; ".join(f"{k}: {m}" for k, m in errors))
        self.errors = errors


def resolve(
    scenario_table: Mapping[str, Any], robot_table: Mapping[str, Any], *, dt: float
) -> ActuatorConfig:
    """One robot's model: its table over the scenario's ``[actuator]`` over the preset.

    A ``model`` in the robot's table starts from that preset and ignores the
    scenario's table.

    Raises:
        ActuatorError: an unknown key or model, a limit that is not > 0, a negative
            latency or one that is not a whole multiple of ``dt`` (s).
    """
    errors: list[tuple[str, str]] = []
    for key in (*scenario_table, *robot_table):
        if key not in ACTUATOR_KEYS:
            errors.append((key, f"unknown key; expected one of: {', '.join(ACTUATOR_KEYS)}"))
    tables = [robot_table] if "model" in robot_table else [scenario_table, robot_table]
    merged: dict[str, Any] = {}
    for t in tables:
        merged.update({k: v for k, v in t.items() if k in ACTUATOR_KEYS})
    model = merged.pop("model", "ideal")
    if not isinstance(model, str) or model not in ACTUATOR_MODELS:
        errors.append(
            ("model", f"unknown model {model!r}; expected one of: {', '.join(ACTUATOR_MODELS)}")
        )
        model = "ideal"
    values = dict(ACTUATOR_MODELS[model])
    for key, value in merged.items():
        if not isinstance(value, int | float) or isinstance(value, bool) or math.isnan(value):
            errors.append((key, f"expected a number, got {value!r}"))
            continue
        x = float(value)
        if key == "latency":
            ratio = x / dt
            if x < 0 or not math.isfinite(x) or abs(ratio - round(ratio)) > 1e-9 * max(1, ratio):
                errors.append(
                    (key, f"must be a whole multiple of dt = {dt} s and >= 0 (s), got {value!r}")
                )
                continue
        elif not x > 0:
            errors.append((key, f"must be > 0 (inf: no limit), got {value!r}"))
            continue
        values[key] = x
    if errors:
        raise ActuatorError(errors)
    return ActuatorConfig(model=model, **values)
