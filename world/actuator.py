"""The actuator model at work: what a commanded ``(v, omega)`` becomes each tick.

The models and the scenario's ``[actuator]`` tables are :mod:`schemas.actuator`; here
:class:`Actuators` delays the commands by the latency, clamps them to the speed limits and
moves the driven velocity toward them by at most ``accel_max dt`` and ``alpha_max dt``.
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np

from schemas.actuator import ActuatorConfig


class Actuators:
    """The actuators of every robot of a world: latency, speed and acceleration limits.

    Args:
        configs: one :class:`ActuatorConfig` per robot, in robot order.
        dt: tick period (s).
    """

    def __init__(self, configs: Sequence[ActuatorConfig], dt: float) -> None:
        self.configs = tuple(configs)
        self.dt = float(dt)
        self.ideal = all(c.ideal for c in self.configs)
        n = len(self.configs)
        self._vmax = np.array([[c.v_max, c.omega_max] for c in self.configs]).reshape(n, 2)
        self._step = self.dt * np.array([[c.accel_max, c.alpha_max] for c in self.configs])
        self._step = self._step.reshape(n, 2)
        self._delay = np.array([int(round(c.latency / self.dt)) for c in self.configs], dtype=int)
        self._ring = np.zeros((int(self._delay.max(initial=0)) + 1, n, 2))
        self.reset()

    def reset(self) -> None:
        """Every robot at rest, no command on its way."""
        self._ring[:] = 0.0
        self._k = 0
        self.velocity = np.zeros((len(self.configs), 2))  #: (R, 2) driven [v, omega]

    def stop(self, i: int) -> None:
        """Robot ``i`` at rest with nothing on its way (after a teleport)."""
        self._ring[:, i] = 0.0
        self.velocity[i] = 0.0

    def apply(self, commands: np.ndarray) -> np.ndarray:
        """The (R, 2) ``[v, omega]`` the robots drive this tick for the (R, 2) commands
        received now (m/s, rad/s); advances the latency line by one tick."""
        if self.ideal:
            return commands
        size = self._ring.shape[0]
        self._ring[self._k % size] = commands
        rows = np.arange(len(self.configs))
        due = self._ring[(self._k - self._delay) % size, rows]  # received `delay` ticks ago
        due[self._delay > self._k] = 0.0  # nothing received that long ago yet
        self._k += 1
        target = np.clip(due, -self._vmax, self._vmax)
        change = np.clip(target - self.velocity, -self._step, self._step)
        self.velocity = self.velocity + change
        return self.velocity.copy()
