"""Which gaps the GP safety function leaves open, per kernel length scale ell.

h is the GP's mean plus ``1 - r``, trained to ``TARGET = -2`` at every LiDAR return
(:mod:`agents.gp`). The CBF row ``grad h . u + h - c >= 0`` (docs/algorithm.md, eq. (11b))
lets h fall to the offset c and no lower: the robot's look-ahead point stops on the level
``h = c`` (0.4 in the moving set). Between two obstacles both sides' terms add up, so h
can stay below c all across a gap the robot's body would fit through, and the robot
cannot enter it. This measures, on synthetic returns thinned as the filter thins them
(d_min = 0.05 m):

* ``wall stand-off``: the distance from a straight wall (returns every 0.05 m) at which h
  reaches ``level`` (where the look-ahead point stops);
* ``wall gap``: the narrowest gap between two parallel walls with h >= ``level`` at its
  centre;
* ``robot gap``: the same between two robots' bodies (circles of radius 0.1 m), the
  gap measured surface to surface.

Run: ``.venv/bin/python -m tests.gp_gaps [--ell 0.18 0.16 0.14 0.12] [--level 0.4 0]``
(docs/filter-history.md, "Gaps the GP closes"). Not a test module (no ``test_``
prefix): ``test_gp_gaps`` checks the figures the default relies on.
"""

from __future__ import annotations

import argparse

import numpy as np

from agents import gp

#: Spacing (m) of the synthetic returns and the thinning distance d_min.
SPACING = 0.05
#: Body radius (m) of the robots forming a gap (``schemas.robot.ROBOT_RADIUS``).
BODY = 0.1


def wall(y: float, *, half_length: float = 1.0) -> np.ndarray:
    """(N, 2) returns (m) along the line at height ``y``, x in [-half_length, half_length]."""
    xs = np.arange(-half_length, half_length + 1e-9, SPACING)
    return np.c_[xs, np.full_like(xs, y)]


def body(cx: float, cy: float, radius: float = BODY) -> np.ndarray:
    """(N, 2) returns (m) all round a circle: a robot seen from everywhere at once."""
    n = max(8, int(2 * np.pi * radius / SPACING))
    a = np.linspace(0.0, 2.0 * np.pi, n, endpoint=False)
    return np.c_[cx + radius * np.cos(a), cy + radius * np.sin(a)]


def h_at(points: np.ndarray, queries: np.ndarray, ell: float) -> np.ndarray:
    """h (M,) at query points (M, 2) (m) of the GP fitted to ``points`` (N, 2) thinned."""
    model = gp.fit(gp.thin_points(points, SPACING), length_scale=ell)
    return model.h(queries)


def wall_standoff(ell: float, level: float) -> float:
    """Distance (m) from a wall at which h first reaches ``level``, to 1 mm."""
    ys = np.arange(0.0, 1.0, 0.001)
    h = h_at(wall(0.0), np.c_[np.zeros_like(ys), ys], ell)
    return float(ys[np.argmax(h >= level)])


def gap_is_open(width: float, ell: float, level: float, *, between: str) -> bool:
    """h >= ``level`` at the centre of a gap ``width`` m wide between two walls or bodies."""
    if between == "walls":
        q = np.array([[0.0, width / 2]])
        return bool(h_at(np.r_[wall(0.0), wall(width)], q, ell)[0] >= level)
    c = BODY + width / 2
    pts = np.r_[body(-c, 0.0), body(c, 0.0)]
    return bool(h_at(pts, np.zeros((1, 2)), ell)[0] >= level)


def narrowest_open_gap(ell: float, level: float, *, between: str) -> float:
    """The narrowest gap (m, to 5 mm) open at its centre (:func:`gap_is_open`)."""
    for width in np.arange(0.05, 2.0, 0.005):
        if gap_is_open(float(width), ell, level, between=between):
            return float(width)
    return float("inf")


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--ell", type=float, nargs="+", default=[0.18, 0.16, 0.14, 0.12])
    parser.add_argument(
        "--level", type=float, nargs="+", default=[0.4, 0.0], help="h levels (0.4: c, moving set)"
    )
    args = parser.parse_args()
    head = ("ell (m)", "level", "wall stand-off (m)", "wall gap open from (m)")
    head += ("robot gap open from (m)",)
    print("| " + " | ".join(head) + " |")
    print("|---:|---:|---:|---:|---:|")
    for level in args.level:
        for ell in args.ell:
            print(
                f"| {ell:.2f} | {level:g} | {wall_standoff(ell, level):.3f} | "
                f"{narrowest_open_gap(ell, level, between='walls'):.3f} | "
                f"{narrowest_open_gap(ell, level, between='bodies'):.3f} |"
            )


if __name__ == "__main__":
    main()
