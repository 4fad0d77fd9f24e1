"""Physics and bookkeeping of world.sim: unicycle motion, walls, contacts, clearance."""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest

from schemas.scenario import load_scenario, parse_scenario
from world.sim import Limits, Sim

DATA = Path(__file__).parent / "data" / "world_nonconvex_replay.npz"


def scenario(robots, obstacles="", lidar=""):
    text = 'name = "t"\nduration = 100.0\n' + lidar + "\n" + obstacles + "\n"
    for k, (start, goal) in enumerate(robots):
        text += f'[[robots]]\nname = "r{k}"\nstart = {list(start)}\ngoal = {list(goal)}\n'
    return parse_scenario(text, source="test")


def drive(sim, command, steps):
    infos = []
    for _ in range(steps):
        infos.append(sim.step(np.array(command, dtype=float)))
    return infos


def events(infos, kind):
    return [e for info in infos for e in info.events if e.kind == kind]


WALL = "[[obstacles]]\nsegment = [[1.0, -1.0], [1.0, 1.0]]"


def test_robot_driven_at_v_for_t_seconds_moves_v_t_along_its_heading():
    sim = Sim(scenario([((0.0, 0.0, math.pi / 6), (5.0, 5.0))]))
    drive(sim, [[0.25, 0.0]], 200)  # 4 s
    x, y, heading = sim.poses()[0]
    assert (x, y) == pytest.approx((math.cos(math.pi / 6), math.sin(math.pi / 6)), abs=1e-12)
    assert heading == pytest.approx(math.pi / 6, abs=1e-12)
    assert sim.time == pytest.approx(4.0) and sim.tick == 200
    assert sim.stats()[0].path_length == pytest.approx(1.0)


def test_turning_integrates_omega():
    sim = Sim(scenario([((0.0, 0.0, 0.0), (5.0, 5.0))]))
    drive(sim, [[0.0, 1.0]], 50)
    assert sim.poses()[0, 2] == pytest.approx(1.0, abs=1e-12)


def test_robot_driven_into_a_wall_stops_at_it_and_counts_one_contact():
    sim = Sim(scenario([((0.0, 0.0, 0.0), (2.0, 0.0))], WALL))
    infos = drive(sim, [[0.3, 0.0]], 300)
    assert sim.poses()[0, 0] == pytest.approx(0.9, abs=1e-4)
    starts = events(infos, "contact_start")
    assert len(starts) == 1 and starts[0].other == "obstacles[0]"
    assert starts[0].position[0] == pytest.approx(1.0, abs=5e-3)
    assert sim.stats()[0].obstacle_contacts == 1 and sim.stats()[0].robot_contacts == 0


def test_robot_pushing_along_a_wall_at_an_angle_slides_and_counts_one_contact():
    long_wall = "[[obstacles]]\nsegment = [[1.0, -5.0], [1.0, 5.0]]"
    sim = Sim(scenario([((0.0, 0.0, math.pi / 4), (2.0, 0.0))], long_wall))
    infos = drive(sim, [[0.3, 0.0]], 300)
    x, y, _ = sim.poses()[0]
    assert x == pytest.approx(0.9, abs=1e-4)
    assert y == pytest.approx(0.3 * 6 / math.sqrt(2), abs=1e-3)  # the part along the wall
    assert len(events(infos, "contact_start")) == 1


def test_backing_off_ends_the_contact_and_touching_again_counts_again():
    sim = Sim(scenario([((0.0, 0.0, 0.0), (2.0, 0.0))], WALL))
    infos = drive(sim, [[0.3, 0.0]], 200) + drive(sim, [[-0.3, 0.0]], 20)
    infos += drive(sim, [[0.3, 0.0]], 40)
    assert len(events(infos, "contact_end")) == 1
    assert len(events(infos, "contact_start")) == 2 and sim.stats()[0].obstacle_contacts == 2


def test_robots_cannot_pass_through_a_polygon():
    box = "[[obstacles]]\npolygon = [[0.5, -0.5], [0.7, -0.5], [0.7, 0.5], [0.5, 0.5]]"
    sim = Sim(scenario([((0.0, 0.0, 0.0), (2.0, 0.0))], box))
    drive(sim, [[1.0, 0.0]], 300)
    assert sim.poses()[0, 0] == pytest.approx(0.4, abs=1e-4)


def test_two_robots_meeting_count_one_robot_contact_each():
    sim = Sim(scenario([((0.0, 0.0, 0.0), (1.0, 0.0)), ((0.6, 0.0, math.pi), (0.0, 0.0))]))
    infos = drive(sim, [[0.2, 0.0], [0.2, 0.0]], 200)
    assert [s.robot_contacts for s in sim.stats()] == [1, 1]
    assert {(e.robot, e.other) for e in events(infos, "contact_start")} == {(0, "r1"), (1, "r0")}
    assert sim.summary()["robot_contacts"] == 1


def test_clearance_is_surface_to_surface():
    disc = "[[obstacles]]\ncircle = { center = [0.3, -0.4], radius = 0.1 }"
    robots = [((0.8, 0.0, 0.0), (0.0, 0.0)), ((0.3, 0.0, 0.0), (0.0, 0.0))]
    sim = Sim(scenario(robots, WALL + "\n" + disc))
    # r0: wall 0.2 from its centre; r1: the disc's rim 0.3 away, r0 0.5 away
    assert sim.clearances() == pytest.approx([0.1, 0.2])


def test_clearance_is_negative_on_overlap():
    sim = Sim(scenario([((0.0, 0.0, 0.0), (1.0, 0.0)), ((1.0, 0.0, 0.0), (0.0, 0.0))]))
    sim.set_pose(1, (0.15, 0.0, 0.0))
    assert sim.clearances() == pytest.approx([-0.05, -0.05])
    assert sim.stats()[0].min_clearance == pytest.approx(-0.05)


def test_clearance_is_capped_when_nothing_is_in_range():
    sim = Sim(scenario([((0.0, 0.0, 0.0), (1.0, 0.0))]))
    assert sim.clearances()[0] == pytest.approx(0.5 - 0.1)


def test_goal_reached_records_the_first_time_the_lookahead_point_is_near():
    sim = Sim(scenario([((0.0, 0.0, 0.0), (0.5, 0.0))]))
    infos = drive(sim, [[0.2, 0.0]], 150)
    (reached,) = events(infos, "goal_reached")
    # look-ahead point at 0.06 + 0.2 t reaches 0.45 at t = 1.95 s
    assert reached.time == pytest.approx(1.96) and sim.stats()[0].reached_at == reached.time


def test_all_reached_waits_for_the_last_robot():
    sim = Sim(scenario([((0.0, 0.0, 0.0), (0.1, 0.0)), ((0.0, 1.0, 0.0), (0.5, 1.0))]))
    assert not sim.all_reached() and sim.reached_times()[0] == 0.0
    drive(sim, [[0.0, 0.0], [0.2, 0.0]], 100)
    assert sim.all_reached() and sim.reached_times()[1] == pytest.approx(1.96)


def test_set_goal_starts_the_reach_time_over():
    sim = Sim(scenario([((0.0, 0.0, 0.0), (0.1, 0.0))]))
    assert sim.stats()[0].reached_at == 0.0
    sim.set_goal(0, (3.0, 0.0))
    assert sim.stats()[0].reached_at is None and sim.goals()[0].tolist() == [3.0, 0.0]


def test_nan_commands_are_replaced_by_zero_and_reported():
    sim = Sim(scenario([((0.0, 0.0, 0.0), (1.0, 0.0)), ((0.0, 1.0, 0.0), (1.0, 1.0))]))
    info = sim.step(np.array([[math.nan, 1.0], [0.1, 0.0]]))
    assert info.bad_command.tolist() == [True, False]
    assert sim.poses()[0].tolist() == [0.0, 0.0, 0.0]
    assert sim.poses()[1, 0] == pytest.approx(0.002)


def test_out_of_limit_commands_are_clamped_and_reported():
    sim = Sim(scenario([((0.0, 0.0, 0.0), (1.0, 0.0))]), limits=Limits(v_max=0.5, omega_max=2.0))
    info = sim.step(np.array([[3.0, -9.0]]))
    assert info.clamped.tolist() == [True]
    assert sim.poses()[0].tolist() == pytest.approx([0.01, 0.0, -0.04])


def test_wrong_command_shape_is_refused():
    sim = Sim(scenario([((0.0, 0.0, 0.0), (1.0, 0.0))]))
    with pytest.raises(ValueError, match=r"shape \(1, 2\)"):
        sim.step(np.zeros(2))


def test_scans_see_walls_and_other_robots():
    sim = Sim(scenario([((0.7, 0.0, 0.0), (0.0, 0.0)), ((0.7, 0.3, 0.0), (0.0, 0.0))], WALL))
    scans = sim.scans()
    assert scans.shape == (2, 360) and scans.dtype == np.float32
    assert scans[0, 0] == pytest.approx(0.3) and scans[1, 0] == pytest.approx(0.3)
    assert scans[0, 90] == pytest.approx(0.2) and scans[1, 270] == pytest.approx(0.2)
    assert np.array_equal(sim.scan(1), scans[1])


def test_same_commands_give_identical_poses():
    s = load_scenario("swap4")
    rng = np.random.default_rng(1)
    commands = np.column_stack(
        [rng.uniform(0, 0.3, (400, 4)).ravel(), rng.uniform(-3, 3, (400, 4)).ravel()]
    ).reshape(400, 4, 2)
    runs = []
    for _ in range(2):
        sim = Sim(s)
        for c in commands:
            sim.step(c)
        runs.append((sim.poses(), sim.scans(), sim.summary()))
    assert np.array_equal(runs[0][0], runs[1][0]) and np.array_equal(runs[0][1], runs[1][1])
    assert runs[0][2] == runs[1][2]


def test_reset_returns_to_the_start():
    sim = Sim(load_scenario("swap4"))
    start = sim.poses()
    drive(sim, np.full((4, 2), 0.2), 100)
    sim.reset()
    assert np.array_equal(sim.poses(), start) and sim.tick == 0 and sim.stats()[0].path_length == 0


def test_replaying_the_published_commands_reproduces_the_published_run():
    ref = np.load(DATA)
    pos, theta, u = ref["pos"], ref["theta"], ref["u"]
    v = u[:, 0] * np.cos(theta) + u[:, 1] * np.sin(theta)
    omega = (-u[:, 0] * np.sin(theta) + u[:, 1] * np.cos(theta)) / 0.06
    sim = Sim(load_scenario("nonconvex"))
    scans = {int(t): k for k, t in enumerate(ref["scan_steps"])}
    for t in range(len(pos) - 1):
        sim.step(np.array([[v[t], omega[t]]]))
        assert sim.poses()[0, :2] == pytest.approx(pos[t + 1], abs=1e-9)
        if t + 1 in scans:
            assert np.abs(sim.scan(0) - ref["ranges"][scans[t + 1]]).max() <= 1e-6
    assert sim.summary()["contacts"] == 0


def test_batched_body_access_is_the_bodies_own_values() -> None:
    """Sim sets and reads every robot body in one pymunk.batch call: the velocities it sets
    are each body's own, and after each step its poses are each body's position and angle,
    bit for bit, in a scene where robots bump into walls, discs and each other."""
    from tools.bench.world import bench_scenario

    sim = Sim(bench_scenario(9))
    rng = np.random.default_rng(3)
    for _ in range(200):
        vx, vy, w = rng.uniform(-0.3, 0.3, (3, sim.n))
        sim._batch.set_velocities(vx, vy, w)
        for i, body in enumerate(sim._bodies):
            assert tuple(body.velocity) == (vx[i], vy[i]) and body.angular_velocity == w[i]
        sim.step(np.column_stack([rng.uniform(0.0, 0.3, sim.n), rng.uniform(-2.0, 2.0, sim.n)]))
        for i, body in enumerate(sim._bodies):
            assert (sim._pose[i, 0], sim._pose[i, 1], sim._pose[i, 2]) == (
                *body.position,
                body.angle,
            )
    assert sum(s.obstacle_contacts + s.robot_contacts for s in sim.stats()) > 0
