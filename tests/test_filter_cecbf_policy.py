"""The ce-cbf circulation policy (agents.direction) and its place in the filter."""

import dataclasses
import math

import numpy as np
import pytest
from hypothesis import assume, given, settings
from hypothesis import strategies as st

from agents.circulation import circulation_direction
from agents.direction import (
    DEFAULT_CONFIG,
    PolicyState,
    pick_sign,
    policy_step,
    way_ahead_matters,
)
from agents.filter import SafetyFilter
from agents.params import FilterParams
from agents.qp import solve_exact

TIE = DEFAULT_CONFIG.tie
STEP = 0.02
HOLDING = PolicyState(True, 1.0, 1, 1.0, 0.0, 0)
#: the start rule without the dwell (tested on its own below): a hold starts at once
NO_DWELL = dataclasses.replace(DEFAULT_CONFIG, hold_dwell=0.0)


def step(
    state,
    *,
    k=1.0,
    d=1.0,
    unom=(0.2, 0.0),
    grad=(-1.0, 0.0),
    view=False,
    ahead=False,
    config=NO_DWELL,
    dt=STEP,
):
    return policy_step(
        state,
        k_cir_free=k,
        goal_distance=d,
        unom=unom,
        grad=grad,
        dt=dt,
        hold_release=0.3,
        hold_threshold=0.99,
        goal_in_view=view,
        way_ahead_clear=ahead or view,
        config=config,
    )


# ---- direction -----------------------------------------------------------------------


def test_the_sense_follows_the_nominal_input_around_the_obstacle():
    # obstacle ahead (+x), grad h = -x; R(+pi/2) grad = -y
    assert pick_sign(0.2, -0.1, -1.0, 0.0, tie=TIE) == 1
    assert pick_sign(0.2, +0.1, -1.0, 0.0, tie=TIE) == -1


def test_a_head_on_meeting_goes_to_plus_pi_over_2_for_every_robot():
    assert pick_sign(0.2, 0.0, -1.0, 0.0, tie=TIE) == 1
    assert pick_sign(-0.2, 0.0, 1.0, 0.0, tie=TIE) == 1


def test_no_gradient_gives_plus_pi_over_2():
    assert pick_sign(0.2, 0.1, 0.0, 0.0, tie=TIE) == 1


def test_inside_the_tie_band_the_sense_stays_as_it_was():
    # a Schmitt trigger: u_nom wavering about the band's edge does not flip the sense
    assert pick_sign(0.2, 0.01, -1.0, 0.0, tie=TIE, current=-1) == -1
    assert pick_sign(0.2, -0.01, -1.0, 0.0, tie=TIE, current=1) == 1
    assert pick_sign(0.2, -0.1, -1.0, 0.0, tie=TIE, current=-1) == 1
    assert pick_sign(0.2, 0.1, -1.0, 0.0, tie=TIE, current=1) == -1


@given(
    st.floats(-math.pi, math.pi),
    st.floats(-math.pi, math.pi),
    st.floats(0.01, 0.3),
    st.sampled_from([1, -1]),
)
def test_while_not_holding_u_cir_never_opposes_u_nom_beyond_the_tie_band(
    a_grad, a_nom, speed, sense
):
    grad = (math.cos(a_grad), math.sin(a_grad))
    unom = (speed * math.cos(a_nom), speed * math.sin(a_nom))
    state, _ = step(PolicyState(sign=sense), k=0.5, unom=unom, grad=grad)
    assert not state.hold
    u_cir = circulation_direction(*grad, state.sign * math.pi / 2)
    assert u_cir[0] * unom[0] + u_cir[1] * unom[1] >= -TIE * speed - 1e-12


def test_a_hold_begins_with_plus_pi_over_2_whatever_u_nom():
    state, k = step(PolicyState(), k=0.995, unom=(0.2, 0.1))
    assert (state.hold, state.sign, k) == (True, 1, 0.995)


def test_a_hold_keeps_its_sense_and_forces_circulation():
    state, k = step(HOLDING, k=-1.0, unom=(0.2, 0.1))
    assert (state.hold, state.sign, k) == (True, 1, 1.0)


# ---- the dwell before a hold starts ---------------------------------------------------


@pytest.mark.parametrize("dt", [0.01, 0.02, 0.05, 0.1])
def test_a_hold_starts_once_its_condition_has_held_for_hold_dwell_seconds(dt):
    """Counted in seconds of the observations' dt, whatever the control rate."""
    cfg = dataclasses.replace(DEFAULT_CONFIG, hold_dwell=0.5)
    state = PolicyState()
    n = round(cfg.hold_dwell / dt)
    for _ in range(n - 1):
        state, k = step(state, k=0.995, config=cfg, dt=dt)
        assert (state.hold, k) == (False, 0.995)
    state, k = step(state, k=0.995, config=cfg, dt=dt)
    assert (state.hold, state.sign, state.pending, k) == (True, 1, 0.0, 0.995)


def test_a_break_in_the_hold_condition_restarts_the_dwell():
    # swap-16 s1: 45 of 59 holds were released by the clear way ahead (mechanism 7) a
    # median 0.62 s after they began; a neighbour crossing the way for a moment is no
    # reason to commit to going round it
    cfg = dataclasses.replace(DEFAULT_CONFIG, hold_dwell=0.5)
    state = PolicyState()
    for _ in range(20):
        state, _ = step(state, k=0.995, config=cfg)
    state, _ = step(state, k=0.995, ahead=True, config=cfg)  # the way clears for a step
    assert (state.hold, state.pending) == (False, 0.0)
    for _ in range(24):
        state, _ = step(state, k=0.995, config=cfg)
    assert not state.hold
    assert step(state, k=0.995, config=cfg)[0].hold


def test_while_a_hold_is_pending_the_sense_follows_u_nom():
    # mechanism 2 still rules while not holding: u_cir never opposes u_nom
    cfg = dataclasses.replace(DEFAULT_CONFIG, hold_dwell=0.5)
    state, _ = step(PolicyState(), k=0.995, unom=(0.2, 0.1), config=cfg)
    assert (state.hold, state.sign) == (False, -1)


def test_without_a_dwell_a_hold_starts_at_once_as_published():
    assert step(PolicyState(), k=0.995, config=NO_DWELL)[0].hold


# ---- release -------------------------------------------------------------------------


def test_progress_ends_the_hold_as_published():
    state, _ = step(HOLDING, k=0.0, d=0.69)
    assert not state.hold


def test_a_hold_without_progress_ends_after_the_stall_time():
    state = HOLDING
    for _ in range(int(DEFAULT_CONFIG.stall / STEP) - 1):
        state, _ = step(state, k=-1.0)
    assert state.hold
    for _ in range(3):
        state, _ = step(state, k=-1.0)
    assert (state.hold, state.escapes) == (False, 1)


def test_after_a_stall_the_next_hold_circulates_the_other_way():
    stalled = HOLDING._replace(stalled=DEFAULT_CONFIG.stall)
    state, _ = step(stalled, k=0.995)
    assert (state.hold, state.sign, state.escapes) == (True, -1, 1)


def test_each_stall_doubles_the_patience():
    second = PolicyState(True, 1.0, -1, 1.0, 1.5 * DEFAULT_CONFIG.stall, 1)
    state, _ = step(second, k=-1.0)
    assert state.hold


def test_approaching_the_goal_restarts_the_stall_clock():
    state, _ = step(HOLDING._replace(stalled=5.0), k=-1.0, d=0.9)
    assert (state.hold, state.stalled, state.best) == (True, 0.0, 0.9)


def test_a_hold_begun_within_eps_d_of_the_goal_ends_halfway_there():
    near = PolicyState(True, 0.25, 1, 0.25, 0.0, 0)  # published: needs d < -0.05
    assert step(near, k=-1.0, d=0.13)[0].hold
    assert not step(near, k=-1.0, d=0.12)[0].hold


def test_far_from_the_goal_the_published_release_distance_holds():
    assert step(HOLDING, k=-1.0, d=0.71)[0].hold
    assert not step(HOLDING, k=-1.0, d=0.69)[0].hold


def test_no_hold_starts_while_the_goal_is_in_view():
    state, k = step(PolicyState(), k=0.999, d=0.3, view=True)
    assert (state.hold, k) == (False, 0.999)


def test_no_hold_starts_while_the_way_ahead_is_clear():
    # it would end at once by the clear-way rule (d = d0): swap-16 seed 1 had 336 such
    # one-step holds, most of its 116 hold switches per robot-minute
    state, k = step(PolicyState(), k=0.999, d=1.5, ahead=True)
    assert (state.hold, k) == (False, 0.999)
    assert step(PolicyState(), k=0.999, d=1.5, ahead=False)[0].hold


def test_a_hold_ends_when_the_goal_comes_into_view():
    assert not step(HOLDING, k=-1.0, d=0.3, view=True)[0].hold


def test_a_clear_way_ahead_ends_a_hold_no_farther_from_the_goal_than_its_start():
    assert not step(HOLDING, k=-1.0, d=0.95, ahead=True)[0].hold


def test_a_clear_way_ahead_keeps_a_hold_that_took_the_robot_away_from_its_goal():
    # backing out of a trap: the way ahead looks free, but leads back in
    state, k = step(HOLDING, k=-1.0, d=1.2, ahead=True)
    assert (state.hold, k) == (True, 1.0)


def test_progress_forgets_earlier_stalls():
    state, _ = step(PolicyState(True, 1.0, -1, 1.0, 0.0, 3), k=0.0, d=0.6)
    assert state.escapes == 0


def test_a_clear_release_keeps_the_escape_count_so_the_next_hold_turns_the_other_way():
    # room-crowd seed 0, tb6: a stall turned it round (escapes 1); the way ahead then
    # looked clear at d <= d0 without any progress. Resetting the count there made the
    # next hold turn the first way again, and the robot orbited the same gap for 60 s.
    escaping = PolicyState(True, 1.0, -1, 1.0, 0.0, 1)
    state, _ = step(escaping, k=-1.0, d=0.99, ahead=True)
    assert (state.hold, state.escapes) == (False, 1)
    state, _ = step(state, k=0.995, d=0.99)
    assert (state.hold, state.sign, state.escapes) == (True, -1, 1)


def test_progress_after_a_clear_release_forgets_earlier_stalls():
    # the robot left the obstacle by a clear way and then got eps_d closer to its goal
    # than where the hold began: that obstacle is behind it
    state, _ = step(PolicyState(True, 1.0, -1, 1.0, 0.0, 1), k=-1.0, d=0.99, ahead=True)
    state, _ = step(state, k=0.0, d=0.75)
    assert state.escapes == 1
    state, _ = step(state, k=0.0, d=0.69)
    assert state.escapes == 0


# ---- in the filter: no equilibrium but the goal --------------------------------------


def disc_scan(center, radius, pose, rays=360, d_max=0.5):
    """Exact ranges from ``pose`` to a disc (m), no return = d_max."""
    x, y, th = pose
    ang = th + np.arange(rays) * 2 * np.pi / rays
    dx, dy = np.cos(ang), np.sin(ang)
    ox, oy = x - center[0], y - center[1]
    b = ox * dx + oy * dy
    c = ox * ox + oy * oy - radius * radius
    disc = b * b - c
    t = -b - np.sqrt(np.maximum(disc, 0.0))
    r = np.where((disc >= 0) & (t > 0), t, d_max)
    return np.minimum(r, d_max).astype(np.float32)


@settings(max_examples=150)
@given(
    st.floats(-math.pi, math.pi),  # bearing of the obstacle from the robot
    st.floats(0.17, 0.45),  # centre distance to the disc surface... plus radius below
    st.floats(0.05, 0.3),  # disc radius
    st.floats(-math.pi, math.pi),  # heading
    st.floats(-math.pi, math.pi),  # goal bearing
    st.floats(0.3, 3.0),  # goal distance
    st.sampled_from(["moving", "static"]),
)
def test_the_default_filter_never_stands_still_away_from_its_goal(
    bearing, gap, radius, heading, goal_bearing, goal_dist, preset
):
    pose = (0.0, 0.0, heading)
    center = ((gap + radius) * math.cos(bearing), (gap + radius) * math.sin(bearing))
    goal = (goal_dist * math.cos(goal_bearing), goal_dist * math.sin(goal_bearing))
    filt = SafetyFilter(FilterParams.preset(preset))
    rec = filt.step(disc_scan(center, radius, pose), pose, goal)[1]
    assert rec.status != "infeasible_kept_previous"
    assert math.hypot(*rec.u) > 1e-3


def test_when_no_input_meets_the_cbf_row_h_still_rises_at_a_quarter_of_the_best_rate():
    # a wall of returns all around at 0.12 m: no input meets the CBF row
    params = FilterParams()
    filt = SafetyFilter(params)
    rec = filt.step(np.full(360, 0.12, dtype=np.float32), (0.0, 0.0, 0.0), (1.0, 0.0))[1]
    best = params.input_bound * np.abs(rec.grad_h).sum()
    assert rec.status == "climb"
    assert rec.grad_h @ rec.u >= DEFAULT_CONFIG.climb * best - 1e-9
    assert np.all(np.abs(rec.u) <= params.input_bound + 1e-12)


def _uneven_room():
    ranges = np.full(360, 0.12, dtype=np.float32)
    ranges[:40] = 0.14  # an uneven room: grad h is not zero
    return ranges


@settings(max_examples=60)
@given(st.floats(-0.2, 0.2), st.floats(-0.2, 0.2))
def test_the_climb_is_the_input_closest_to_the_previous_one_that_raises_h_at_that_rate(px, py):
    params = FilterParams()
    filt = SafetyFilter(params)
    filt._prev_u = (px, py)
    rec = filt.step(_uneven_room(), (0.0, 0.0, 0.0), (1.0, 0.0), dt=0.02)[1]
    gx, gy = rec.grad_h
    rate = DEFAULT_CONFIG.climb * params.input_bound * (abs(gx) + abs(gy))
    expected = solve_exact((px, py), [(gx, gy, rate)], box=params.input_bound)
    assert rec.status == "climb"
    assert rec.u == pytest.approx(expected, abs=1e-6)
    assert rec.grad_h @ rec.u >= rate - 1e-9


def test_a_previous_input_that_raises_h_fast_enough_is_kept_in_the_climb():
    """The published answer to an infeasible QP (keep the previous input), where it is
    safe: no jump of the command from step to step while the robot climbs."""
    params = FilterParams()
    filt = SafetyFilter(params)
    first = filt.step(_uneven_room(), (0.0, 0.0, 0.0), (1.0, 0.0), dt=0.02)[1]
    assert first.status == "climb"
    gx, gy = first.grad_h
    prev = (math.copysign(params.input_bound, gx), math.copysign(params.input_bound, gy))
    filt._prev_u = prev  # the steepest ascent: raises h faster than the climb rate
    rec = filt.step(_uneven_room(), (0.0, 0.0, 0.0), (1.0, 0.0), dt=0.02)[1]
    assert rec.status == "climb"
    assert rec.u == pytest.approx(prev, abs=1e-9)


# ---- the smoothness term of the QP's cost --------------------------------------------


def _cost(u, unom, prev, w):
    return float(np.sum((u - unom) ** 2) + w * np.sum((u - prev) ** 2))


@settings(max_examples=60)
@given(
    st.floats(-math.pi, math.pi),  # bearing of a disc
    st.floats(0.12, 0.35),  # gap to its surface
    st.floats(-0.2, 0.2),  # previous input, x
    st.floats(-0.2, 0.2),  # previous input, y
    st.floats(0.005, 0.1),  # dt (s)
)
def test_the_smoothness_term_keeps_the_rows_and_minimises_its_cost(bearing, gap, px, py, dt):
    """With any previous input and any dt the answer satisfies the CBF row and the box
    (the rows are the published ones), and no feasible input has a lower cost
    |u - u_nom|^2 + (smooth/dt) |u - u_prev|^2."""
    params = FilterParams(smooth=0.2)
    pose = (0.0, 0.0, 0.3)
    center = ((gap + 0.15) * math.cos(bearing), (gap + 0.15) * math.sin(bearing))
    filt = SafetyFilter(params)
    filt._prev_u = (px, py)
    rec = filt.step(disc_scan(center, 0.15, pose), pose, (2.0, 0.5), dt=dt)[1]
    assume(rec.status == "solved")
    u, g = rec.u, rec.grad_h
    rhs = params.offset - rec.h
    bound = params.input_bound
    assert g @ u >= rhs - 1e-6
    assert np.all(np.abs(u) <= bound + 1e-9)
    rows = [(g[0], g[1], rhs)]
    if rec.k_sts == rec.k_sts and np.any(rec.u_cir):
        rows.append((rec.u_cir[0], rec.u_cir[1], rec.k_sts))
        assert rec.u_cir @ u >= rec.k_sts - 1e-6
    w, prev = params.smooth / dt, np.array((px, py))
    rng = np.random.default_rng(0)
    for cand in rng.uniform(-bound, bound, size=(400, 2)):
        if all(a * cand[0] + b * cand[1] >= c for a, b, c in rows):
            assert _cost(u, rec.u_nom, prev, w) <= _cost(cand, rec.u_nom, prev, w) + 1e-7


def test_without_the_smoothness_term_the_qp_projects_u_nom_as_published():
    params = FilterParams(smooth=0.0)
    pose = (0.0, 0.0, 0.0)
    filt = SafetyFilter(params)
    filt._prev_u = (-0.1, 0.1)  # ignored
    rec = filt.step(disc_scan((0.35, 0.05), 0.1, pose), pose, (2.0, 0.0), dt=0.02)[1]
    assert rec.status == "solved"
    rows = [(rec.grad_h[0], rec.grad_h[1], params.offset - rec.h)]
    rows.append((rec.u_cir[0], rec.u_cir[1], rec.k_sts))
    expected = solve_exact(tuple(rec.u_nom), rows, box=params.input_bound)
    assert rec.u == pytest.approx(expected, abs=1e-5)


@pytest.mark.parametrize("variant", ["ce-cbf-paper", "circulation", "cbf-qp"])
def test_the_other_variants_keep_the_published_rules(variant):
    filt = SafetyFilter(FilterParams(variant=variant))
    assert not filt.spec.policy


RESUME = dataclasses.replace(NO_DWELL, resume_time=1.0)


def _clear_release_then_hold(wait: float, d_hold: float, config=RESUME):
    """A hold begun at d0 = 1.0, ended by the clear way ahead at d = 0.99, then a hold
    that starts again at ``d_hold`` after ``wait`` s of free steps."""
    state, _ = step(
        PolicyState(True, 1.0, 1, 1.0, 0.0, 0), k=-1.0, d=0.99, ahead=True, config=config
    )
    assert not state.hold
    for _ in range(round(wait / STEP)):
        state, _ = step(state, k=0.0, d=0.99, config=config)
    state, _ = step(state, k=0.995, d=d_hold, config=config)
    assert state.hold
    return state


def test_a_hold_that_starts_again_soon_after_a_clear_release_resumes_its_d0():
    # corridor-headon under the TurtleBot3 Burger limits (3.2 rad/s^2): the robot was
    # still turning the last hold's way when the next hold began 0.3 s later, and the
    # hold then took it away from its goal; with d0 taken where that hold began no
    # clear way ended it, and it carried the robot back into its room (16 s, then a
    # stall; both robots alike). docs/filter-history.md
    state = _clear_release_then_hold(0.3, 0.95)
    assert state.d0 == 1.0
    # 3 cm back from where it began, the clear way ahead ends it (d <= d0 = 1.0) ...
    assert not step(state, k=-1.0, d=0.98, ahead=True, config=RESUME)[0].hold
    # ... which a hold with d0 = 0.95 would not
    fresh = state._replace(d0=0.95)
    assert step(fresh, k=-1.0, d=0.98, ahead=True, config=RESUME)[0].hold


def test_a_resumed_hold_never_moves_d0_closer_to_the_goal():
    assert _clear_release_then_hold(0.3, 1.01).d0 == 1.01


def test_a_hold_that_starts_later_than_resume_time_after_a_clear_release_is_new():
    assert _clear_release_then_hold(RESUME.resume_time + 0.1, 0.95).d0 == 0.95


def test_a_hold_after_a_stall_or_after_progress_does_not_resume_the_last_d0():
    stalled = PolicyState(True, 1.0, 1, 1.0, RESUME.stall + 1.0, 0)
    state, _ = step(stalled, k=0.0, d=0.98, config=RESUME)
    assert (state.hold, state.escapes) == (False, 1)
    state, _ = step(state, k=0.995, d=0.97, config=RESUME)
    assert (state.hold, state.d0) == (True, 0.97)
    progress = PolicyState(True, 1.0, 1, 1.0, 0.0, 0)
    state, _ = step(progress, k=0.0, d=0.6, config=RESUME)
    assert not state.hold
    state, _ = step(state, k=0.995, d=0.61, config=RESUME)
    assert (state.hold, state.d0) == (True, 0.61)


def test_by_default_every_hold_starts_at_the_current_distance_as_published():
    assert DEFAULT_CONFIG.resume_time == 0.0
    assert _clear_release_then_hold(0.02, 0.95, config=NO_DWELL).d0 == 0.95


@settings(max_examples=300, deadline=None)
@given(
    hold=st.booleans(),
    d0=st.floats(0.0, 2.0),
    sign=st.sampled_from((-1, 1)),
    best=st.floats(0.0, 2.0),
    stalled=st.floats(0.0, 40.0),
    escapes=st.integers(0, 3),
    pending=st.floats(0.0, 1.0),
    since_clear=st.floats(0.0, 2.0),
    k=st.floats(-1.0, 1.0),
    d=st.floats(0.0, 2.0),
    may_hold=st.booleans(),
    may_release=st.booleans(),
)
def test_the_way_ahead_is_not_read_where_way_ahead_matters_says_so(
    hold, d0, sign, best, stalled, escapes, pending, since_clear, k, d, may_hold, may_release
):
    # the filter skips the straight-way test where this says it cannot matter
    state = PolicyState(hold, d0, sign, best, stalled, escapes, pending, since_clear)
    config = dataclasses.replace(DEFAULT_CONFIG, hold_dwell=0.04, resume_time=1.0)
    assume(not way_ahead_matters(state, k_cir_free=k, goal_distance=d, hold_threshold=0.99))
    answers = [
        policy_step(
            state,
            k_cir_free=k,
            goal_distance=d,
            unom=(0.2, 0.05),
            grad=(-1.0, 0.1),
            dt=STEP,
            hold_release=0.3,
            hold_threshold=0.99,
            way_ahead_clear=clear,
            config=config,
            may_hold=may_hold,
            may_release=may_release,
        )
        for clear in (False, True)
    ]
    assert repr(answers[0]) == repr(answers[1])  # repr: NaN d0 compares equal to itself


def test_way_ahead_matters_where_a_hold_starts_or_ends_by_a_clear_way():
    free = PolicyState()
    assert way_ahead_matters(free, k_cir_free=1.0, goal_distance=1.0, hold_threshold=0.99)
    assert not way_ahead_matters(free, k_cir_free=0.5, goal_distance=1.0, hold_threshold=0.99)
    assert way_ahead_matters(HOLDING, k_cir_free=0.5, goal_distance=1.0, hold_threshold=0.99)
    assert not way_ahead_matters(HOLDING, k_cir_free=0.5, goal_distance=1.1, hold_threshold=0.99)
    # and the rule it stands for: a clear way ends this hold at d = d0, not at d > d0
    assert not step(HOLDING, k=0.5, d=1.0, ahead=True)[0].hold
    assert step(HOLDING, k=0.5, d=1.1, ahead=True)[0].hold
