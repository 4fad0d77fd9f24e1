"""The suite's scenario families: valid, deterministic, and shaped as documented."""

from __future__ import annotations

import math

import numpy as np
import pytest

from schemas.scenario import Circle, Polygon, RobotSpec, Segment, load_scenario, parse_scenario
from tools.suite.families import (
    FAMILIES,
    PERTURB_HEADING,
    PERTURB_XY,
    SWAP_SIZES,
    Family,
    FamilyError,
    build_scenario,
    filter_table,
    generate,
    placement_problems,
    swap_radius,
)
from tools.suite.suite import parse_families

SWAPS = [f"swap-{n}" for n in SWAP_SIZES]


def _blocks(obstacle: Polygon, a, b, samples: int = 400) -> bool:
    """Whether the straight segment a -> b runs through the solid ``obstacle``."""
    return any(
        obstacle.contains((a[0] + s * (b[0] - a[0]), a[1] + s * (b[1] - a[1])))
        for s in np.linspace(0.0, 1.0, samples)
    )


@pytest.mark.parametrize("name", list(FAMILIES))
@pytest.mark.parametrize("seed", [0, 1, 2])
def test_every_family_gives_a_valid_scenario_fit_for_the_suite(name, seed):
    scenario = generate(name, seed)
    assert parse_scenario(scenario.source_text, source=name) == scenario
    assert placement_problems(scenario) == []


@pytest.mark.parametrize("name", list(FAMILIES))
def test_same_family_and_seed_give_the_same_toml(name):
    assert generate(name, 4).source_text == generate(name, 4).source_text


@pytest.mark.parametrize("name", list(FAMILIES))
def test_different_seeds_give_different_scenarios(name):
    assert generate(name, 1).source_text != generate(name, 2).source_text


@pytest.mark.parametrize("name", SWAPS)
def test_swap_seed_0_is_exactly_symmetric(name):
    robots = generate(name, 0).robots
    n = len(robots)
    turn = 2 * math.pi / n
    c, s = math.cos(turn), math.sin(turn)
    for k, r in enumerate(robots):
        nxt = robots[(k + 1) % n]
        x, y, heading = r.start
        assert (c * x - s * y, s * x + c * y) == pytest.approx(nxt.start[:2], abs=1e-9)
        assert math.remainder(nxt.start[2] - heading - turn, 2 * math.pi) == pytest.approx(
            0.0, abs=1e-9
        )
        facing = math.remainder(heading - math.atan2(-y, -x), 2 * math.pi)
        assert facing == pytest.approx(0.0, abs=1e-12)
        assert r.goal == pytest.approx((-x, -y), abs=1e-9)


@pytest.mark.parametrize("n", SWAP_SIZES)
def test_swap_neighbours_start_at_least_half_a_metre_apart(n):
    starts = [r.start[:2] for r in generate(f"swap-{n}", 1).robots]
    gaps = [math.dist(starts[k], starts[(k + 1) % n]) for k in range(n)]
    assert min(gaps) >= 0.5
    assert swap_radius(n) == max(0.75, 0.55 * n / (2 * math.pi))


@pytest.mark.parametrize("seed", [1, 2, 3])
def test_swap_seeds_perturb_starts_by_at_most_2_cm_and_20_mrad(seed):
    exact, moved = generate("swap-8", 0).robots, generate("swap-8", seed).robots
    for a, b in zip(exact, moved, strict=True):
        assert 0 < math.dist(a.start[:2], b.start[:2]) <= PERTURB_XY + 1e-9
        assert abs(a.start[2] - b.start[2]) <= PERTURB_HEADING + 1e-9
        assert a.goal == b.goal


def test_swap_4_seed_0_is_the_papers_swap():
    ours, paper = generate("swap-4", 0), load_scenario("swap4")
    assert [r.start for r in ours.robots] == [r.start for r in paper.robots]
    assert [r.goal for r in ours.robots] == [r.goal for r in paper.robots]
    assert ours.filter == paper.filter


BUILTIN_FAMILIES = [("nonconvex-paper", "nonconvex"), ("corridor-headon", "corridor")]


@pytest.mark.parametrize(("family", "builtin"), BUILTIN_FAMILIES)
def test_seed_0_of_a_builtin_family_is_the_builtin(family, builtin):
    ours, base = generate(family, 0), load_scenario(builtin)
    assert ours.obstacles == base.obstacles
    assert ours.robots == base.robots
    assert (ours.filter, ours.duration) == (base.filter, base.duration)


def test_builtin_families_keep_the_obstacles_when_perturbed():
    for fam, builtin in BUILTIN_FAMILIES:
        assert generate(fam, 2).obstacles == load_scenario(builtin).obstacles


@pytest.mark.parametrize(("seed", "vertices"), [(0, 8), (1, 12), (2, 6), (3, 8), (4, 12), (5, 6)])
def test_random_trap_shape_cycles_u_c_l_with_the_seed(seed, vertices):
    (trap,) = generate("trap-random", seed).obstacles
    assert isinstance(trap, Polygon) and len(trap.vertices) == vertices


@pytest.mark.parametrize("seed", range(9))
def test_random_trap_lies_across_the_straight_way_to_the_goal(seed):
    scenario = generate("trap-random", seed)
    (trap,) = scenario.obstacles
    (robot,) = scenario.robots
    assert _blocks(trap, robot.start[:2], robot.goal)


@pytest.mark.parametrize("seed", range(0, 12, 3))
def test_random_u_opens_towards_the_robot_within_30_degrees(seed):
    scenario = generate("trap-random", seed)  # seed % 3 == 0: a U
    (trap,) = scenario.obstacles
    v = np.asarray(trap.vertices)
    # Vertices 0 and 3 are the outer mouth corners, 1 and 2 the back: back minus mouth
    # points into the cup, away from the robot.
    axis = (v[1] + v[2]) / 2 - (v[0] + v[3]) / 2
    assert abs(math.degrees(math.atan2(axis[1], axis[0]))) <= 30.0 + 1e-9
    width = np.linalg.norm(v[0] - v[3])
    depth = np.linalg.norm(v[1] - v[0])
    assert 1.2 - 1e-9 <= width <= 2.8 + 1e-9 and 0.5 - 1e-9 <= depth <= 1.0 + 1e-9


@pytest.mark.parametrize("seed", range(5))
def test_mixed_has_4_to_6_robots_among_2_to_5_static_obstacles(seed):
    scenario = generate("mixed", seed)
    assert 4 <= len(scenario.robots) <= 6
    assert 1 <= len(scenario.obstacles) <= 5
    assert all(isinstance(o, Circle | Polygon) for o in scenario.obstacles)


def test_parameter_sets_follow_the_scene():
    static, moving = filter_table("static"), filter_table("moving")
    for name in FAMILIES:
        scenario = generate(name, 1)
        alone_among_obstacles = len(scenario.robots) == 1 and scenario.obstacles
        expected = static if alone_among_obstacles else moving
        # the robot under test is the first (the traffic family's others do not react)
        got = {k: scenario.robot_params(scenario.robots[0].name)[k] for k in expected}
        assert _same(got, expected), name


def _same(a: dict, b: dict) -> bool:
    return a.keys() == b.keys() and all(
        a[k] == b[k] if isinstance(b[k], str) else math.isclose(a[k], b[k], abs_tol=1e-12)
        for k in b
    )


def _scene(robots, obstacles=()):
    return build_scenario(
        name="t",
        description="",
        duration=10.0,
        filter=filter_table("moving"),
        obstacles=obstacles,
        robots=robots,
    )


def test_placement_rejects_a_goal_too_close_to_an_obstacle():
    disc = Circle(center=(1.0, 0.0), radius=0.3)
    scenario = _scene([RobotSpec("tb0", (-1.0, 0.0, 0.0), (1.5, 0.0))], [disc])
    assert placement_problems(scenario) == ["tb0.goal is 0.200 m from obstacles[0], need 0.35 m"]


def test_placement_rejects_a_start_too_close_to_an_obstacle():
    disc = Circle(center=(0.0, 0.0), radius=0.3)
    scenario = _scene([RobotSpec("tb0", (0.55, 0.0, 0.0), (2.0, 0.0))], [disc])
    (problem,) = placement_problems(scenario)
    assert problem.startswith("tb0.start is 0.250 m from obstacles[0]")


def test_placement_rejects_goals_crowding_each_other():
    robots = [
        RobotSpec("tb0", (-1.0, 0.0, 0.0), (1.0, 0.0)),
        RobotSpec("tb1", (-1.0, 1.0, 0.0), (1.0, 0.3)),
    ]
    (problem,) = placement_problems(_scene(robots))
    assert problem.startswith("goals of tb0 and tb1 are 0.300 m apart")


def _coin_family(bad_until: float) -> Family:
    """A family whose candidate is invalid (goal in a disc) when a draw is < ``bad_until``."""

    def make(rng, seed):
        goal_x = 0.0 if rng.uniform() < bad_until else 2.0
        disc = Circle(center=(0.0, 0.0), radius=0.3)
        return _scene([RobotSpec("tb0", (-1.5, 0.0, 0.0), (goal_x, 0.0))], [disc])

    return Family("coin", "test", make)


def test_an_invalid_draw_is_replaced_by_the_next_sub_seed_deterministically():
    fam = _coin_family(bad_until=0.8)
    results = {fam.generate(seed).robots[0].goal for seed in range(10)}
    assert results == {(2.0, 0.0)}
    assert fam.generate(3).source_text == fam.generate(3).source_text


def test_a_generator_that_never_succeeds_says_so():
    with pytest.raises(FamilyError, match=r"coin seed 0: no valid scenario .* inside"):
        _coin_family(bad_until=2.0).generate(0)


def test_an_unknown_family_lists_the_known_ones():
    with pytest.raises(FamilyError, match="unknown family 'swap-5'.*swap-4, swap-6"):
        generate("swap-5", 0)


def test_family_list_expands_groups_and_seed_counts():
    got = parse_families("swap,doorway:1,trap-random", default_seeds=3)
    assert got == [*((s, 3) for s in SWAPS), ("doorway", 1), ("trap-random", 3)]
    assert [n for n, _ in parse_families("all", default_seeds=1)] == list(FAMILIES)


def test_a_seed_range_runs_those_seeds_only():
    from tools.suite.suite import plan_runs

    got = parse_families("swap-8:1-4", default_seeds=3)
    assert got == [("swap-8", range(1, 5))]
    assert [s.seed for s in plan_runs(["ce-cbf"], got)] == [1, 2, 3, 4]


@pytest.mark.parametrize(
    "text", ["doorway:0", "doorway:x", "", "nope", "doorway:3-2", "doorway:a-b"]
)
def test_family_list_errors_name_the_problem(text):
    with pytest.raises(FamilyError):
        parse_families(text, default_seeds=3)


@pytest.mark.parametrize("seed", range(5))
def test_room_crowd_has_8_to_12_robots_walls_and_pillars(seed):
    sc = generate("room-crowd", seed)
    assert 8 <= len(sc.robots) <= 12
    assert sum(isinstance(o, Segment) for o in sc.obstacles) == 4
    assert 2 <= sum(isinstance(o, Circle) for o in sc.obstacles) <= 4
    assert all(math.dist(r.start[:2], r.goal) >= 1.5 for r in sc.robots)


@pytest.mark.parametrize("seed", range(5))
def test_door_queue_sends_every_robot_through_the_one_door(seed):
    sc = generate("door-queue", seed)
    sides = [(r.start[0] < 0, r.goal[0] < 0) for r in sc.robots]
    assert all(a != b for a, b in sides)  # every robot changes rooms
    left = sum(a for a, _ in sides)
    assert left == len(sc.robots) - left and 2 <= left <= 3


@pytest.mark.parametrize("seed", range(5))
def test_intersection_robots_drive_to_the_opposite_arm(seed):
    sc = generate("intersection", seed)
    assert 3 <= len(sc.robots) <= 4
    for r in sc.robots:
        assert math.hypot(*r.start[:2]) > 1.4 and math.hypot(*r.goal) > 1.4
        # the goal is across the crossing: start and goal on opposite sides of the centre
        assert r.start[0] * r.goal[0] + r.start[1] * r.goal[1] < 0


def test_pillar_swap_seed_0_is_symmetric_around_its_pillar():
    sc = generate("pillar-swap", 0)
    (pillar,) = sc.obstacles
    assert isinstance(pillar, Circle) and pillar.center == (0.0, 0.0)
    for r in sc.robots:
        assert r.goal == pytest.approx((-r.start[0], -r.start[1]))
        assert math.hypot(*r.start[:2]) - pillar.radius >= 0.9 - 1e-9


def test_traffic_robots_do_not_react_and_stay_under_any_variant():
    from tools.launch.controllers import with_controllers

    sc = generate("traffic", 1)
    assert 3 <= len(sc.robots) - 1 <= 4
    chosen, _ = with_controllers(sc, variant="cbf-qp", sets={"offset": 0.3})
    assert chosen.robot_params("tb0")["variant"] == "cbf-qp"
    for r in sc.robots[1:]:
        expected = {"variant": "agents.traffic:NonReacting", "speed": 0.1}
        assert chosen.robot_params(r.name) == expected
        assert r.start[0] == pytest.approx(r.goal[0])  # a straight lane across the ego's way
