"""Controllers that fail in known ways (they drive straight at 0.1 m/s otherwise)."""

from __future__ import annotations

import threading

from agents.controller import Command, Observation


class Straight:
    """Drives straight ahead; counts its steps."""

    def __init__(self, *, speed: float = 0.1) -> None:
        self.speed = speed
        self.steps = 0
        self.seeds: list[int] = []

    def reset(self, *, seed: int) -> None:
        self.seeds.append(seed)
        self.steps = 0

    def step(self, obs: Observation) -> Command:
        self.steps += 1
        return Command(v=self.speed, omega=0.0)


class RaisesEvery(Straight):
    """Raises ZeroDivisionError on every ``every``-th step."""

    def __init__(self, *, every: int = 10, speed: float = 0.1) -> None:
        super().__init__(speed=speed)
        self.every = every

    def step(self, obs: Observation) -> Command:
        cmd = super().step(obs)
        if self.steps % self.every == 0:
            raise ZeroDivisionError(f"step {self.steps} divides by zero")
        return cmd


class NanEvery(RaisesEvery):
    """Answers v = NaN on every ``every``-th step."""

    def step(self, obs: Observation) -> Command:
        try:
            return super().step(obs)
        except ZeroDivisionError:
            return Command(v=float("nan"), omega=0.0)


class Hangs(Straight):
    """Blocks in its second step until ``release`` is set."""

    def __init__(self) -> None:
        super().__init__()
        self.release = threading.Event()

    def step(self, obs: Observation) -> Command:
        cmd = super().step(obs)
        if self.steps == 2:
            self.release.wait(30.0)
        return cmd


class NotAController:
    """Has no step()."""

    def reset(self, *, seed: int) -> None:
        pass


class NeedsGain:
    """A required parameter, typed."""

    def __init__(self, *, gain: float, label: str = "x") -> None:
        if gain < 0:
            raise ValueError(f"gain must be >= 0, got {gain}")
        self.gain = gain

    def reset(self, *, seed: int) -> None:
        pass

    def step(self, obs: Observation) -> Command:
        return Command(v=0.0, omega=self.gain)
