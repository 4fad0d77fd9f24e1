"""LiDAR ray casting against analytic cases and the published simulation's scans."""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest

from schemas.scenario import load_scenario
from world.lidar import SegmentGrid, cast

NO_CIRCLES = np.empty((0, 3))
NO_SEGMENTS = np.empty((0, 4))
DATA = Path(__file__).parent / "data" / "world_nonconvex_replay.npz"


def one_scan(
    origin,
    heading=0.0,
    *,
    rays=360,
    max_range=0.5,
    segments=NO_SEGMENTS,
    circles=NO_CIRCLES,
    skip=None,
):
    return cast(
        np.array([origin], float),
        np.array([heading]),
        rays=rays,
        max_range=max_range,
        segments=segments,
        circles=circles,
        skip_circle=None if skip is None else np.array([skip]),
    )[0]


def test_nothing_in_range_reads_exactly_max_range():
    scan = one_scan((0.0, 0.0), segments=np.array([[2.0, -1.0, 2.0, 1.0]]))
    assert scan.dtype == np.float32 and scan.shape == (360,)
    assert np.all(scan == np.float32(0.5))


def test_wall_ahead_reads_its_perpendicular_distance_and_the_slant_beside_it():
    scan = one_scan((0.0, 0.0), segments=np.array([[0.3, -1.0, 0.3, 1.0]]), rays=8)
    assert scan[0] == pytest.approx(0.3)
    assert scan[1] == pytest.approx(0.3 * math.sqrt(2))
    assert scan[7] == pytest.approx(0.3 * math.sqrt(2))
    assert np.all(scan[2:7] == np.float32(0.5))


def test_rays_are_counted_from_the_heading():
    wall = np.array([[-1.0, 0.25, 1.0, 0.25]])  # a wall at y = 0.25
    scan = one_scan((0.0, 0.0), heading=math.pi / 2, segments=wall)
    assert scan[0] == pytest.approx(0.25)
    assert scan[90] == np.float32(0.5)


def test_circle_ahead_reads_distance_to_its_rim():
    scan = one_scan((0.0, 0.0), circles=np.array([[0.4, 0.0, 0.1]]))
    assert scan[0] == pytest.approx(0.3)
    half_angle = math.degrees(math.asin(0.1 / 0.4))
    assert np.all(scan[: int(half_angle)] < 0.5) and scan[int(half_angle) + 1] == np.float32(0.5)


def test_ray_from_inside_a_circle_reads_its_exit():
    assert one_scan((0.0, 0.0), circles=np.array([[0.05, 0.0, 0.2]]))[0] == pytest.approx(0.25)


def test_robot_sees_another_robot_and_ignores_itself():
    bodies = np.array([[0.0, 0.0, 0.1], [0.0, 0.35, 0.1]])
    ranges = cast(
        bodies[:, :2],
        np.zeros(2),
        rays=360,
        max_range=0.5,
        segments=NO_SEGMENTS,
        circles=bodies,
        skip_circle=np.array([0, 1]),
    )
    assert ranges[0, 90] == pytest.approx(0.25)
    assert ranges[1, 270] == pytest.approx(0.25)
    assert ranges[0, 0] == np.float32(0.5)  # not its own body at 0.1


def test_without_skipping_a_robot_sees_its_own_body():
    assert one_scan((0.0, 0.0), circles=np.array([[0.0, 0.0, 0.1]]))[0] == pytest.approx(0.1)


def test_nearest_of_several_obstacles_wins():
    segs = np.array([[0.45, -1.0, 0.45, 1.0], [0.2, -0.05, 0.2, 0.05]])
    assert one_scan((0.0, 0.0), segments=segs, circles=np.array([[0.35, 0.0, 0.05]]))[0] == (
        pytest.approx(0.2)
    )


def test_grid_gives_the_same_scans_as_plain_segments():
    rng = np.random.default_rng(0)
    a = rng.uniform(-3, 3, (200, 2))
    segs = np.hstack([a, a + rng.uniform(-0.4, 0.4, (200, 2))])
    origins = rng.uniform(-3, 3, (40, 2))
    headings = rng.uniform(-math.pi, math.pi, 40)
    kwargs = dict(rays=90, max_range=0.5, circles=NO_CIRCLES)
    plain = cast(origins, headings, segments=segs, **kwargs)
    gridded = cast(origins, headings, segments=SegmentGrid(segs, radius=0.5), **kwargs)
    assert np.array_equal(plain, gridded)
    assert (plain < 0.5).any()


def test_grid_finds_walls_for_points_outside_it():
    grid = SegmentGrid(np.array([[0.0, 0.0, 1.0, 0.0]]), radius=0.5)
    pi, si, dist = grid.near(np.array([[0.5, -0.4], [5.0, 5.0]]))
    assert pi.tolist() == [0] and si.tolist() == [0] and dist[0] == pytest.approx(0.4)


def test_scans_of_the_published_nonconvex_run_are_reproduced_exactly():
    ref = np.load(DATA)
    steps = ref["scan_steps"]
    s = load_scenario("nonconvex")
    mine = cast(
        ref["pos"][steps],
        ref["theta"][steps],
        rays=360,
        max_range=0.5,
        segments=s.segments(),
        circles=NO_CIRCLES,
    )
    assert np.abs(mine - ref["ranges"]).max() <= 1e-6


def reference_range(origin, angle, segments, circles, max_range):
    """One ray, the slow obvious way: every segment and circle, in plain Python."""
    ox, oy = origin
    dx, dy = math.cos(angle), math.sin(angle)
    best = max_range
    for ax, ay, bx, by in segments:
        ex, ey = bx - ax, by - ay
        denom = dx * ey - dy * ex
        if denom == 0:
            continue
        wx, wy = ax - ox, ay - oy
        t, u = (wx * ey - wy * ex) / denom, (wx * dy - wy * dx) / denom
        if t >= 0 and 0 <= u <= 1:
            best = min(best, t)
    for cx, cy, r in circles:
        wx, wy = cx - ox, cy - oy
        b, q = wx * dx + wy * dy, wx * wx + wy * wy - r * r
        if b * b - q >= 0:
            t = b - math.sqrt(b * b - q) if q > 0 else b + math.sqrt(b * b - q)
            if t >= 0:
                best = min(best, t)
    return best


def test_random_scenes_agree_with_a_ray_by_ray_reference():
    rng = np.random.default_rng(7)
    a = rng.uniform(-1, 1, (30, 2))
    segs = np.hstack([a, a + rng.uniform(-0.6, 0.6, (30, 2))])
    circles = np.column_stack([rng.uniform(-1, 1, (10, 2)), rng.uniform(0.02, 0.2, 10)])
    origins = rng.uniform(-1, 1, (12, 2))
    headings = rng.uniform(-math.pi, math.pi, 12)
    got = cast(
        origins,
        headings,
        rays=72,
        max_range=0.5,
        segments=SegmentGrid(segs, radius=0.5),
        circles=circles,
    )
    want = np.array(
        [
            [reference_range(o, h + j * 2 * math.pi / 72, segs, circles, 0.5) for j in range(72)]
            for o, h in zip(origins, headings, strict=True)
        ]
    )
    assert np.abs(got - want).max() <= 1e-6
    assert (want < 0.5).mean() > 0.2
