"""One robot's GP safety function h as an RGB image (the paper's Fig. 5 look).

Red where h < 0 (unsafe), white on the boundary h = 0, green where h > 0 (safe); the
colour saturates at ``|h| = vmax``. The GP is refitted from the training points the
robot's filter record carries (:func:`agents.gp.fit`), with that robot's parameters.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from agents import gp

RED = np.array([215.0, 40.0, 40.0])
WHITE = np.array([255.0, 255.0, 255.0])
GREEN = np.array([40.0, 170.0, 70.0])


@dataclass(frozen=True)
class HeatGrid:
    """A square grid of ``n`` x ``n`` cells of side ``2 * half_width / n`` (m) centred on
    ``center`` (x, y) in m."""

    center: tuple[float, float]
    half_width: float
    n: int

    def queries(self) -> np.ndarray:
        """Cell centres (n*n, 2) in m, row 0 at the top (largest y), x increasing along rows."""
        cx, cy = self.center
        step = 2.0 * self.half_width / self.n
        offs = -self.half_width + step * (np.arange(self.n) + 0.5)
        xs = cx + offs
        ys = cy - offs  # image rows go down, y goes up
        gx, gy = np.meshgrid(xs, ys)
        return np.column_stack((gx.ravel(), gy.ravel()))


def safety_colors(h: np.ndarray, *, vmax: float) -> np.ndarray:
    """Colours (..., 3) uint8 for values ``h`` (...): red < 0 < green, white at 0."""
    s = np.clip(np.asarray(h, dtype=float) / vmax, -1.0, 1.0)[..., None]
    neg = WHITE + (RED - WHITE) * (-np.minimum(s, 0.0))
    pos = WHITE + (GREEN - WHITE) * np.maximum(s, 0.0)
    return np.where(s < 0.0, neg, pos).round().astype(np.uint8)


def heat_image(points: np.ndarray, grid: HeatGrid, *, params: object | None = None) -> np.ndarray:
    """The image (n, n, 3) uint8 of h over ``grid`` for GP training points (N, 2) (m).

    ``params``: an :class:`agents.params.FilterParams` (length scale, sigma_f, sigma_y,
    robot radius); the defaults when None. With no point, h = 1 - r everywhere (green).
    """
    from agents.params import FilterParams

    p = params if params is not None else FilterParams()
    pts = np.asarray(points, dtype=float).reshape(-1, 2)
    model = gp.fit(
        pts,
        length_scale=p.length_scale,
        sigma_f=p.gp_sigma_f,
        sigma_y=p.gp_sigma_y,
        robot_radius=p.robot_radius,
    )
    h = model.h(grid.queries()).reshape(grid.n, grid.n)
    return safety_colors(h, vmax=max(1e-6, 1.0 - p.robot_radius))
