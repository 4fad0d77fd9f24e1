"""Scene helpers: nodes that grow, polygon filling, map bounds."""

from __future__ import annotations

import numpy as np

from schemas.messages import StaticMap
from tools.viewer.scene import Growable, map_bounds, triangulate


class FakeNode:
    def __init__(self, points: np.ndarray, colors: np.ndarray) -> None:
        self.points, self.colors, self.visible = points, colors, True


def _growable() -> tuple[Growable, list[FakeNode]]:
    made: list[FakeNode] = []

    def make(points: np.ndarray, colors: np.ndarray) -> FakeNode:
        made.append(FakeNode(points, colors))
        return made[-1]

    return Growable(make), made


def _points(n: int) -> tuple[np.ndarray, np.ndarray]:
    pts = np.column_stack((np.arange(n), np.zeros(n), np.zeros(n))).astype(np.float32)
    return pts, np.tile(np.array([[10, 20, 30]], np.uint8), (n, 1))


def test_a_growable_node_pads_with_copies_of_the_first_item():
    g, made = _growable()
    g.set(*_points(3))
    assert len(made[0].points) == g.capacity >= 3
    np.testing.assert_array_equal(
        made[0].points[3:], np.repeat(made[0].points[:1], g.capacity - 3, 0)
    )


def test_a_growable_node_keeps_its_size_while_the_items_fit():
    g, made = _growable()
    g.set(*_points(10))
    g.set(*_points(4))
    assert len(made) == 1 and len(made[0].points) == g.capacity


def test_a_growable_node_is_made_again_when_the_items_outgrow_it():
    g, made = _growable()
    g.set(*_points(3))
    g.set(*_points(g.capacity + 1))
    assert len(made) == 2 and len(made[1].points) >= len(made[0].points) + 1


def test_no_items_hide_the_node():
    g, made = _growable()
    g.set(*_points(3))
    g.set(None, None)
    assert not made[0].visible
    g.set(*_points(2))
    assert made[0].visible


def _area(poly: np.ndarray) -> float:
    x, y = poly[:, 0], poly[:, 1]
    return 0.5 * abs(float(np.sum(x * np.roll(y, -1) - np.roll(x, -1) * y)))


def test_a_nonconvex_polygon_is_filled_exactly():
    cup = np.array([[0, 0], [3, 0], [3, 3], [2, 3], [2, 1], [1, 1], [1, 3], [0, 3]], float)
    faces = triangulate(cup)
    assert len(faces) == len(cup) - 2
    assert sum(_area(cup[f]) for f in faces) == _area(cup)


def test_map_bounds_cover_obstacles_goals_and_starts():
    m = StaticMap(
        segments=np.array([0.0, 0.0, 2.0, 0.0]),
        circles=np.array([5.0, 5.0, 1.0]),
        robot_goals=np.array([-3.0, 1.0]),
    )
    assert map_bounds(m, np.array([[0.0, -2.0]])) == (-3.0, -2.0, 6.0, 6.0)
