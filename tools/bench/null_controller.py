"""A controller that does nothing: the cost of the stack without any filter.

``zencbf bench scale --controller tools.bench.null_controller:ZeroCommand`` runs every
agent with it: each step still goes through the agent's whole path (scan and pose
decoded and checked, the observation built, the controller's thread, the command and
the FilterRecord encoded and put), so what such a run costs per robot-step is the
floor of the architecture (agent process, its Zenoh session, the router, the world)
before any filtering. The robots stand still at their starts.
"""

from __future__ import annotations

from agents.controller import Command, Observation


class ZeroCommand:
    """Answers every observation with ``v = omega = 0`` (and no diagnostics)."""

    def reset(self, *, seed: int) -> None:
        """Nothing to forget."""

    def step(self, obs: Observation) -> Command:
        """``Command(0, 0)`` whatever ``obs`` holds."""
        return Command(v=0.0, omega=0.0, status="null")
