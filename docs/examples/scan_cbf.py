"""A CBF-QP on the raw LiDAR scan, without the GP: a zencbf controller in about 40 lines.

One CBF row per 30-degree sector of the scan, for its nearest return p_i:
h_i = |x - p_i| - r - margin at the look-ahead point x, and the QP
``min |u - u_nom|^2 s.t. grad h_i . u + alpha h_i >= 0`` is solved exactly by
Hildreth's dual coordinate ascent; the per-axis speed bound is then applied by clipping.
Run it with ``PYTHONPATH=docs/examples`` (README, "Write your own controller").
"""

import math

import numpy as np

from agents.controller import Command, Observation


class ScanCbf:
    def __init__(self, *, speed: float = 0.2, gain: float = 1.0, margin: float = 0.1,
                 alpha: float = 1.0, lookahead: float = 0.06, sectors: int = 12) -> None:
        if not (speed > 0 and lookahead > 0 and alpha > 0 and sectors >= 1):
            raise ValueError("speed (m/s), lookahead (m), alpha (1/s), sectors must be > 0")
        self.speed, self.gain, self.margin, self.alpha = speed, gain, margin, alpha
        self.l, self.sectors = lookahead, sectors

    def reset(self, *, seed: int) -> None:
        pass  # no state, nothing random

    def step(self, obs: Observation) -> Command:
        x, y, th = obs.pose
        c, s = math.cos(th), math.sin(th)
        p = np.array([x + self.l * c, y + self.l * s])  # the look-ahead point (m)
        u_nom = self.gain * (np.asarray(obs.goal) - p)
        u_nom *= min(1.0, self.speed / max(np.linalg.norm(u_nom), 1e-12))
        pts = obs.returns()  # (k, 2) world-frame LiDAR returns (m)
        d = np.linalg.norm(pts - p, axis=1)
        sector = (np.arctan2(*(pts - p).T[::-1]) // (2 * math.pi / self.sectors)).astype(int)
        rows = [np.flatnonzero(sector == k) for k in np.unique(sector)]
        nearest = [r[np.argmin(d[r])] for r in rows]
        grad = (p - pts[nearest]) / d[nearest, None]  # (m, 2) unit gradients of the h_i
        h = d[nearest] - obs.robot_radius - self.margin
        u, lam = u_nom.copy(), np.zeros(len(nearest))
        for _ in range(50 if len(nearest) else 0):  # Hildreth: G u >= -alpha h
            before = lam.copy()
            for i in range(len(nearest)):
                new = max(0.0, lam[i] + (-self.alpha * h[i] - grad[i] @ u))
                u, lam[i] = u + (new - lam[i]) * grad[i], new
            if np.abs(lam - before).max() < 1e-9:
                break
        u = np.clip(u, -self.speed / math.sqrt(2), self.speed / math.sqrt(2))
        v, omega = u[0] * c + u[1] * s, (u[1] * c - u[0] * s) / self.l
        h_min = float(h.min()) if len(h) else math.inf
        return Command(v=v, omega=omega, h=h_min, u=u, u_nom=u_nom, status="solved")
