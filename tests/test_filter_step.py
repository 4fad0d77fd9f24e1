"""SafetyFilter.step: variants, statuses, input bounds, bad inputs, reset, records."""

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from hypothesis.extra.numpy import arrays

from agents import gp
from agents.filter import SafetyFilter
from agents.nominal import nominal_input
from agents.params import VARIANTS, FilterParams

RAYS = 360
POSE = (0.0, 0.0, 0.0)
GOAL = (1.0, 0.0)


def wall_scan(distance=0.3, half_width_deg=40):
    """A wall ahead (+x) at ``distance`` (m) from the centre, seen by rays near 0 deg."""
    r = np.full(RAYS, 0.5, dtype=np.float32)
    for j in range(-half_width_deg, half_width_deg + 1):
        d = distance / math.cos(math.radians(j))
        if d < 0.5:
            r[j % RAYS] = d
    return r


def side_scan(distance=0.3):
    """The same wall on the robot's left (+y): no push into it when driving along +x."""
    return np.roll(wall_scan(distance), 90)


def bound():
    return FilterParams().input_bound


@pytest.fixture(params=VARIANTS)
def variant(request):
    return request.param


def make(variant="ce-cbf", **kw):
    return SafetyFilter(FilterParams(variant=variant, **kw), rays=RAYS, max_range=0.5)


def test_nothing_detected_applies_u_nom_clipped_to_the_bounds(variant):
    # smooth = 0: ce-cbf's smoothness term off (the other variants have none)
    _, rec = make(variant, smooth=0.0).step(np.full(RAYS, 0.5), POSE, (3.06, 0.3))
    assert rec.status == "no_obstacle" and rec.h == 1.0 and rec.n_points == 0
    ux, uy = nominal_input(0.06, 0.0, 3.06, 0.3, p_gain=1.0, speed_limit=FilterParams().speed_limit)
    assert ux > bound()
    assert rec.u.tolist() == [bound(), uy]


def test_nothing_detected_with_the_smoothness_term_applies_its_target_clipped():
    f = make("ce-cbf", smooth=0.2)
    f._prev_u = (0.1, -0.05)
    _, rec = f.step(np.full(RAYS, 0.5), POSE, (3.06, 0.3), dt=0.02)
    ux, uy = nominal_input(0.06, 0.0, 3.06, 0.3, p_gain=1.0, speed_limit=FilterParams().speed_limit)
    w = 0.2 / 0.02
    tx, ty = (ux + w * 0.1) / (1 + w), (uy - w * 0.05) / (1 + w)
    assert rec.u.tolist() == pytest.approx([min(tx, bound()), max(min(ty, bound()), -bound())])


def test_nothing_detected_keeps_inputs_within_bounds_for_any_goal(variant):
    f = make(variant)
    for goal in [(5.0, 0.0), (0.0, -5.0), (-3.0, 4.0), (0.01, 0.0)]:
        _, rec = f.step(np.full(RAYS, np.inf), POSE, goal)
        assert np.all(np.abs(rec.u) <= bound())


def test_wall_ahead_slows_the_robot_and_records_the_gp(variant):
    (v, _), rec = make(variant).step(wall_scan(0.25), POSE, GOAL)
    assert rec.status == "solved" and rec.reason == ""
    assert rec.variant == variant
    assert 0 < rec.n_points < rec.n_detected
    assert rec.points.shape == (rec.n_points, 2)
    assert rec.grad_h[0] < 0.0  # h falls towards the wall
    assert rec.u[0] < rec.u_nom[0]
    assert v == pytest.approx(rec.u[0])


def test_cbf_qp_never_circulates_or_holds():
    f = make("cbf-qp")
    _, rec = f.step(wall_scan(0.2), POSE, GOAL)
    assert not rec.hold and rec.u_cir.tolist() == [0.0, 0.0]


def test_head_on_approach_starts_a_hold_in_ce_cbf(variant):
    f = make(variant)
    # ce-cbf starts a hold once its condition has held for hold_dwell s (0.2 s)
    dwell = f.params.policy.hold_dwell if variant == "ce-cbf" else 0.0
    for _ in range(round(dwell / 0.02) + 1):
        _, rec = f.step(wall_scan(0.18, 60), POSE, GOAL, dt=0.02)
    assert rec.k_cir > 0.99
    assert rec.hold == (variant in ("ce-cbf", "ce-cbf-paper"))


def test_hold_forces_k_cir_one_until_the_robot_is_hold_release_closer():
    f = make("ce-cbf-paper")
    f.step(wall_scan(0.18, 60), POSE, GOAL)
    _, rec = f.step(side_scan(), POSE, GOAL)  # k_cir of a wall alongside is about -1
    assert rec.hold and rec.k_cir == 1.0
    _, rec = f.step(side_scan(), (0.29, 0.0, 0.0), GOAL)  # 0.29 m closer to the goal
    assert rec.hold
    _, rec = f.step(side_scan(), (0.31, 0.0, 0.0), GOAL)  # 0.31 m closer
    assert not rec.hold and rec.k_cir < -0.9


def test_circulation_turns_the_input_to_the_left_of_the_obstacle():
    _, rec = make("circulation").step(wall_scan(0.18, 60), POSE, GOAL)
    assert rec.u_cir.tolist() == pytest.approx([0.0, -1.0], abs=1e-6)  # grad h turned +90 deg
    assert rec.u_cir @ rec.u >= rec.k_sts - 1e-9


@settings(max_examples=40, deadline=None)
@given(
    arrays(np.float32, RAYS, elements=st.floats(0.0625, 0.625, width=32)),
    st.floats(-math.pi, math.pi),
    st.sampled_from(VARIANTS),
)
def test_input_bounds_and_k_cir_range_always_hold(ranges, theta, variant):
    f = make(variant)
    for goal in [(1.0, 0.3), (-1.0, -1.0)]:
        (v, omega), rec = f.step(ranges, (0.0, 0.0, theta), goal)
        assert math.isfinite(v) and math.isfinite(omega)
        assert np.all(np.abs(rec.u) <= bound())
        if rec.status != "no_obstacle":
            assert -1.0 <= rec.k_cir <= 1.0


@settings(max_examples=40, deadline=None)
@given(
    arrays(
        np.float64,
        st.integers(355, 365),
        elements=st.one_of(
            st.floats(-1.0, 1.0), st.just(math.nan), st.just(math.inf), st.just(-math.inf)
        ),
    )
)
def test_any_scan_gives_a_finite_command(ranges):
    (v, omega), rec = make().step(ranges, POSE, GOAL)
    assert math.isfinite(v) and math.isfinite(omega)
    if len(ranges) != RAYS:
        assert (v, omega) == (0.0, 0.0) and rec.status == "bad_scan"
        assert f"expected {RAYS} ranges" in rec.reason


def test_negative_rays_are_reported_in_the_reason():
    r = wall_scan()
    r[100:103] = -1.0
    _, rec = make().step(r, POSE, GOAL)
    assert rec.status == "solved" and rec.n_invalid == 3
    assert rec.reason == "3 negative range(s) ignored"


@pytest.mark.parametrize(
    ("pose", "goal"), [((math.nan, 0.0, 0.0), GOAL), (POSE, (math.inf, 0.0)), ((0.0, 0.0), GOAL)]
)
def test_bad_pose_or_goal_gives_zero_command(pose, goal):
    cmd, rec = make().step(wall_scan(), pose, goal)
    assert cmd == (0.0, 0.0) and rec.status == "bad_input" and rec.reason


def test_bad_scan_leaves_the_state_alone():
    f = make("ce-cbf-paper")
    f.step(wall_scan(0.18, 60), POSE, GOAL)
    cmd, rec = f.step(np.zeros(10), POSE, GOAL)
    assert cmd == (0.0, 0.0) and rec.status == "bad_scan" and f.hold


def test_scan_pose_places_the_points():
    f = make()
    _, a = f.step(wall_scan(0.3), (0.1, 0.0, 0.0), GOAL, scan_pose=(0.0, 0.0, 0.0))
    assert a.points[:, 0].min() == pytest.approx(0.3, abs=1e-6)


def test_reset_restores_the_initial_behaviour():
    f = make("ce-cbf-paper")
    scans = [wall_scan(0.18, 60), wall_scan(0.3), np.full(RAYS, 0.5), wall_scan(0.22, 30)]
    poses = [POSE, (0.05, 0.02, 0.3), (0.1, 0.0, 0.1), (0.1, 0.05, -0.2)]
    first = [f.step(s, p, GOAL) for s, p in zip(scans, poses, strict=True)]
    f.reset()
    again = [f.step(s, p, GOAL) for s, p in zip(scans, poses, strict=True)]
    for (c1, r1), (c2, r2) in zip(first, again, strict=True):
        assert c1 == c2 and r1.hold == r2.hold and r1.u.tolist() == r2.u.tolist()


def test_records_time_the_step():
    _, rec = make().step(wall_scan(), POSE, GOAL)
    assert rec.solve_time_us > 0.0


def test_record_points_and_beta_reproduce_h_at_the_lookahead_point():
    p = FilterParams()
    _, rec = SafetyFilter(p).step(wall_scan(0.25), (0.0, 0.1, 0.4), GOAL)
    look = np.array([[0.06 * math.cos(0.4), 0.1 + 0.06 * math.sin(0.4)]])
    h = gp.evaluate(
        rec.points, rec.beta, look, length_scale=p.length_scale, robot_radius=p.robot_radius
    )
    assert h[0] == pytest.approx(rec.h, abs=1e-9)
    assert gp.fit_params(rec.points, p).h(look)[0] == pytest.approx(rec.h, abs=1e-9)
