"""agents/policy.py: the ce-cbf policy's explicit modes and transition events, over the
unchanged hold and standstill rules (agents/direction.py, agents/standstill.py)."""

from __future__ import annotations

import dataclasses
import math

import numpy as np

from agents.direction import DEFAULT_CONFIG, PolicyState, policy_step, yield_or_push
from agents.filter import SafetyFilter
from agents.params import FilterParams
from agents.policy import ESCAPE, FREE, HOLD, MODES, Policy
from agents.standstill import PUSH, YIELD, StandstillState, coin, standstill_step

DT = 0.02
EPS_D, THRESHOLD = 0.3, 0.99
#: the rules past the start dwell (``hold_dwell``, tested in test_filter_cecbf_policy.py):
#: a hold starts at the first step its condition holds
NO_DWELL = dataclasses.replace(DEFAULT_CONFIG, hold_dwell=0.0)


def _step(policy: Policy, *, k=0.0, d=2.0, at=(0.0, 0.0), view=False, clear=False):
    return policy.step(
        k_cir_free=k,
        goal_distance=d,
        unom=(0.2, 0.0),
        grad=(-1.0, 0.0),
        robot=at,
        dt=DT,
        hold_release=EPS_D,
        hold_threshold=THRESHOLD,
        goal_in_view=view,
        way_ahead_clear=clear,
    )


def test_a_hold_begins_and_ends_by_progress():
    policy = Policy(seed=1, config=NO_DWELL)
    out = _step(policy, k=0.995, d=2.0)
    assert (out.mode, out.event, out.k_cir, out.sign) == (HOLD, "hold", 0.995, 1)
    assert _step(policy, k=0.5, d=1.9, at=(0.1, 0.0)).event == ""  # still held
    out = _step(policy, k=0.5, d=1.6, at=(0.4, 0.0))
    assert (out.mode, out.event) == (FREE, "progress")


def test_the_goal_in_view_ends_a_hold():
    policy = Policy(seed=1, config=NO_DWELL)
    _step(policy, k=0.995)
    out = _step(policy, k=0.5, at=(0.1, 0.0), view=True, clear=True)
    assert (out.mode, out.event) == (FREE, "goal_in_view")


def test_a_stalled_hold_turns_into_an_escape_the_other_way():
    policy = Policy(seed=1, config=NO_DWELL)
    _step(policy, k=0.995)
    out = None
    for k in range(int(DEFAULT_CONFIG.stall / DT) + 2):
        # it orbits (moves, so the standstill rule stays out) without getting closer
        out = _step(policy, k=0.995, at=(0.1 * np.cos(k / 20), 0.1 * np.sin(k / 20)))
        if out.event:
            break
    assert (out.mode, out.event, out.sign) == (ESCAPE, "stall+hold", -1)


def test_standing_still_draws_a_coin_yield_or_push():
    policy = Policy(seed=7, config=NO_DWELL)
    events = {_step(policy, k=0.2).event for _ in range(int(DEFAULT_CONFIG.still_time / DT) + 2)}
    assert events & {"yield", "push"}
    assert policy.mode in ("yield", "push")


def test_the_policy_is_the_rules_it_wraps_step_for_step():
    """The same k_cir and states as the rules composed by hand: the standstill rule
    first, then the hold rule, which neither keeps nor starts a hold while pushing and
    ends none while yielding."""
    rng = np.random.default_rng(3)
    policy = Policy(seed=11)
    state, still = PolicyState(), StandstillState()
    cfg = DEFAULT_CONFIG
    x = y = 0.0
    d = 3.0
    for _ in range(3000):
        k = float(rng.choice([0.2, 0.995, 0.6]))
        d = max(0.0, d + rng.uniform(-0.01, 0.008))
        x, y = x + rng.uniform(-0.004, 0.004), y + rng.uniform(-0.004, 0.004)
        view, clear = bool(rng.uniform() < 0.05), bool(rng.uniform() < 0.1)
        unom, grad = tuple(rng.normal(size=2)), tuple(rng.normal(size=2))
        out = policy.step(
            k_cir_free=k, goal_distance=d, unom=unom, grad=grad, robot=(x, y), dt=DT,
            hold_release=EPS_D, hold_threshold=THRESHOLD, goal_in_view=view,
            way_ahead_clear=clear,
        )  # fmt: skip
        still = standstill_step(
            still, x=x, y=y, goal_distance=d, dt=DT, seed=11,
            still_distance=cfg.still_distance, still_time=cfg.still_time,
            yield_time=cfg.yield_time, goal_tolerance=cfg.still_goal_tolerance,
        )  # fmt: skip
        pushing, yielding = still.mode == PUSH, still.mode == YIELD
        state, k_cir = policy_step(
            state._replace(hold=False) if pushing else state, k_cir_free=k,
            goal_distance=d, unom=unom, grad=grad, dt=DT, hold_release=EPS_D,
            hold_threshold=THRESHOLD, goal_in_view=view, way_ahead_clear=clear,
            config=cfg, may_hold=not pushing, may_release=not yielding,
        )  # fmt: skip
        if still.mode:
            state, k_cir = yield_or_push(
                state, k_cir, mode=still.mode, k_cir_free=k, goal_distance=d
            )
        assert (out.k_cir, out.sign) == (k_cir, state.sign)
        assert policy.state == state and policy.standstill == still
        assert out.mode in MODES


def test_the_filter_records_the_mode_and_only_ce_cbf_has_one():
    ranges = np.full(360, 0.5, dtype=np.float32)
    ranges[170:190] = 0.25  # a wall behind, nothing ahead
    for variant, expect in (("ce-cbf", FREE), ("ce-cbf-paper", "")):
        f = SafetyFilter(FilterParams(variant=variant), rays=360, max_range=0.5)
        rec = f.step_si(ranges, (0.0, 0.0, 0.0), (2.0, 0.0))
        assert rec.mode == expect and rec.event == ""


def test_the_recorded_sense_is_the_one_the_circulation_row_used():
    """Sense +1: theta_cir = +pi/2, -1: -pi/2 (what goes into FilterRecord.sense); ce-cbf
    takes it from u_nom (the goal left or right of a wall ahead), the published variants
    fix it at +1, cbf-qp has no circulation (0)."""
    from agents.circulation import circulation_direction

    ranges = np.full(360, 0.5, dtype=np.float32)
    ranges[350:] = ranges[:10] = 0.3  # a wall ahead
    senses = {}
    for variant in ("ce-cbf", "ce-cbf-paper", "circulation", "cbf-qp"):
        for side in (0.6, -0.6):
            f = SafetyFilter(FilterParams(variant=variant), rays=360, max_range=0.5)
            rec = f.step_si(ranges, (0.0, 0.0, 0.0), (2.0, side))
            senses[variant, side] = rec.sense
            if rec.sense:
                used = circulation_direction(*rec.grad_h, rec.sense * math.pi / 2.0)
                np.testing.assert_allclose(rec.u_cir, used, atol=1e-12)
            else:
                assert not np.any(rec.u_cir)
    assert senses == {
        ("ce-cbf", 0.6): -1,
        ("ce-cbf", -0.6): 1,
        **{(v, s): 1 for v in ("ce-cbf-paper", "circulation") for s in (0.6, -0.6)},
        ("cbf-qp", 0.6): 0,
        ("cbf-qp", -0.6): 0,
    }


def test_the_policy_numbers_are_filter_parameters():
    from agents.direction import DEFAULT_CONFIG as DEFAULTS

    assert FilterParams().policy == DEFAULTS
    f = SafetyFilter(FilterParams(stall=8.0, yield_time=1.5), rays=360, max_range=0.5)
    assert f.policy.config.stall == 8.0 and f.policy.config.yield_time == 1.5


def test_an_impossible_policy_number_is_refused_with_its_range():
    import pytest

    from agents.params import ParamError

    with pytest.raises(ParamError, match=r"release_fraction must be in \[0, 1\]"):
        FilterParams(release_fraction=1.5)


def _standing_still(dt: float, steps: int) -> int:
    """Coins a ce-cbf robot facing a wall, not moving, draws in ``steps`` steps ``dt`` apart."""
    import dataclasses

    from agents.builtin import CeCbf
    from agents.controller import Observation

    ctrl = CeCbf()
    ctrl.reset(seed=5)
    ranges = np.full(360, np.inf, dtype=np.float32)
    ranges[-20:] = ranges[:20] = 0.3  # a wall 0.3 m ahead, the goal beyond it
    base = dataclasses.replace(Observation.example(), goal=(2.0, 0.0), ranges=ranges)
    for k in range(steps):
        ctrl.step(dataclasses.replace(base, stamp=k * dt, dt=dt if k else 0.0))
    return ctrl.filter.policy.standstill.draws


def test_the_policy_timers_count_the_observations_dt():
    # still_time is 3 s: 100 steps are 4 s at 25 Hz, 2 s at 50 Hz
    assert _standing_still(0.04, 100) >= 1
    assert _standing_still(0.02, 100) == 0


def test_the_command_carries_the_mode_and_its_events_in_closed_loop():
    """corridor-headon seed 0 (exactly symmetric), ell 0.18 m: the robots hold, and the standstill
    coin breaks the tie; every mode and event the Commands carry is the policy's."""
    from tools.launch.local import run_local
    from tools.suite.families import generate

    seen: dict[str, set[str]] = {"modes": set(), "events": set()}

    def keep(_tick, _robot, _obs, cmd):
        seen["modes"].add(cmd.mode)
        seen["events"].update(e for e in cmd.event.split("+") if e)

    from tools.launch.controllers import with_controllers

    # at the published ell 0.18 m and the published cost with holds starting at once
    # (smooth 0, hold_dwell 0), where this scene needs the hold and the coin (at
    # ce-cbf's own 0.14 m the robots pass without either; at 0.18 m with the default
    # smoothness term one robot livelocks: filter-history.md, "Issue 13: the standstill
    # radius, and smooth")
    scene, _ = with_controllers(
        generate("corridor-headon", 0),
        sets={"gp_length_scale": 0.18, "smooth": 0.0, "hold_dwell": 0.0},
    )
    assert run_local(scene, on_step=keep)["success"]
    assert seen["modes"] <= set(MODES) and {FREE, HOLD} <= seen["modes"]
    assert "hold" in seen["events"] and seen["events"] & {"yield", "push"}


def _pushing(seed: int = 2) -> Policy:
    """A policy that stood still (no hold) until its first coin said push (seed 2: tails)."""
    from agents.standstill import PUSH

    policy = Policy(seed=seed, config=NO_DWELL)
    for _ in range(int(DEFAULT_CONFIG.still_time / DT) + 2):
        _step(policy, k=0.2)
    assert policy.standstill.mode == PUSH and policy.mode == "push"
    return policy


def _push_step(policy: Policy, k: float):
    # u_nom = +y, grad h = -x: t = u_nom . R(+pi/2) g = -0.2 < -tie |u_nom|, so the free
    # sense is -1; a hold (no stall yet) would take +1
    return policy.step(
        k_cir_free=k, goal_distance=2.0, unom=(0.0, 0.2), grad=(-1.0, 0.0), robot=(0.0, 0.0),
        dt=DT, hold_release=EPS_D, hold_threshold=THRESHOLD, goal_in_view=False,
        way_ahead_clear=False,
    )  # fmt: skip


def test_while_pushing_no_hold_starts_and_the_sense_follows_u_nom():
    """Push = no hold for yield_time s: k_cir_free above 1 - eps_c starts none (no
    ``hold`` event, d0 kept) and the sense stays mechanism 2's, step after step, however
    k_cir_free wavers about the threshold (it flipped with it: room-crowd s0 tb6)."""
    policy = _pushing()
    assert math.isnan(policy.state.d0)  # no hold has begun yet
    for k in (0.995, 0.98, 0.995, 0.999, 0.5, 0.995):
        out = _push_step(policy, k)
        assert (out.mode, out.event, out.sign, out.k_cir) == ("push", "", -1, k), out
        assert not policy.state.hold and math.isnan(policy.state.d0)


def test_a_push_ends_a_running_hold_with_the_push_event_only():
    from agents.standstill import PUSH

    policy = Policy(seed=2, config=NO_DWELL)
    _step(policy, k=0.995)  # a hold starts; the robot stays where it is
    out = None
    for _ in range(int(DEFAULT_CONFIG.still_time / DT) + 2):
        out = _step(policy, k=0.995)
        if policy.standstill.mode:
            break
    assert policy.standstill.mode == PUSH
    assert (out.mode, out.event) == ("push", "push") and not policy.state.hold


def _yielding() -> Policy:
    """A policy that stood still (no hold) until its first coin said yield."""
    seed = next(s for s in range(100) if coin(s, 1))  # heads: yield
    policy = Policy(seed=seed, config=NO_DWELL)
    for _ in range(int(DEFAULT_CONFIG.still_time / DT) + 2):
        if _step(policy, k=0.2).event == "yield":
            break
    assert policy.standstill.mode == YIELD and policy.mode == "yield" and policy.state.hold
    return policy


def test_while_yielding_the_hold_lasts_and_keeps_where_it_began():
    """Yield = hold for yield_time s: no release rule ends the yield's hold, so no event
    and d0 where the yield began, however the way ahead, the goal and k_cir_free look.
    Before, a clear way ahead (d <= d0) released it every step and yield_or_push started
    another at once with d0 = d: a ``clear`` event every 20 ms (swap4, Robotarium noise)."""
    policy = _yielding()
    d0, sign = policy.state.d0, policy.state.sign
    steps = 0
    while policy.standstill.mode == YIELD:
        d = 2.0 - 0.001 * steps  # creeping towards the goal, under eps_d
        view = steps % 7 == 6
        k = 0.2 if steps % 2 else 0.995
        # it moves (0.1 m/s), so no new coin comes when the yield is over
        out = _step(policy, k=k, d=d, at=(0.002 * steps, 0.0), clear=True, view=view)
        if policy.standstill.mode != YIELD:
            break
        assert (out.mode, out.event, out.k_cir, out.sign) == ("yield", "", 1.0, sign), out
        assert policy.state.hold and policy.state.d0 == d0
        steps += 1
    assert steps >= int(DEFAULT_CONFIG.yield_time / DT) - 2
    # the yield over, the rules apply to its hold again: the way ahead clear, d <= d0
    assert (out.mode, out.event) == (FREE, "clear") and not policy.state.hold
