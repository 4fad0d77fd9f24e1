"""agents.standstill: a robot that stands still yields or pushes, by a coin of its own."""

import math

import pytest

from agents.direction import PolicyState, yield_or_push
from agents.standstill import (
    NONE,
    PUSH,
    YIELD,
    StandstillState,
    coin,
    robot_seed,
    standstill_step,
)

DT = 0.02
RULE = dict(still_distance=0.02, still_time=3.0, yield_time=3.0, goal_tolerance=0.1)


def stand(state, seconds, *, x=0.0, y=0.0, d=1.0, seed=7):
    for _ in range(round(seconds / DT)):
        state = standstill_step(state, x=x, y=y, goal_distance=d, dt=DT, seed=seed, **RULE)
    return state


def test_three_seconds_standing_still_draws_a_coin():
    assert stand(StandstillState(), 2.9).mode == NONE
    state = stand(StandstillState(), 3.1)
    assert state.mode in (YIELD, PUSH) and state.draws == 1


def test_the_mode_lasts_the_yield_time_then_ends():
    state = stand(StandstillState(), 3.1)
    assert stand(state, 2.9).mode == state.mode
    for k in range(160):  # driving on: the mode runs out and no new coin is drawn
        state = standstill_step(state, x=0.03 * k, y=0.0, goal_distance=1.0, dt=DT, seed=7, **RULE)
    assert (state.mode, state.draws) == (NONE, 1)


def test_moving_restarts_the_clock():
    state = stand(StandstillState(), 2.5)
    state = stand(state, 0.02, x=0.03)
    assert stand(state, 2.5, x=0.03).mode == NONE


def test_small_jitter_counts_as_standing_still():
    state = stand(StandstillState(), 1.5)
    assert stand(state, 1.6, x=0.015).mode != NONE


def test_a_robot_at_its_goal_draws_no_coin():
    assert stand(StandstillState(), 10.0, d=0.05).draws == 0


def test_the_coin_is_the_robots_own_and_repeats():
    assert coin(robot_seed("tb0"), 1) == coin(robot_seed("tb0"), 1)
    draws = [coin(robot_seed("tb0"), k) for k in range(1, 201)]
    assert 70 < sum(draws) < 130  # a fair coin
    other = [coin(robot_seed("tb1"), k) for k in range(1, 201)]
    assert draws != other


def test_yielding_starts_a_hold_with_plus_pi_over_2():
    state, k = yield_or_push(
        PolicyState(sign=-1), -0.5, mode=YIELD, k_cir_free=-0.5, goal_distance=1.2
    )
    assert (state.hold, state.sign, state.d0, k) == (True, 1, 1.2, 1.0)


def test_yielding_keeps_a_running_hold_as_it_is():
    held = PolicyState(True, 2.0, -1, 1.5, 4.0, 1)
    assert yield_or_push(held, 1.0, mode=YIELD, k_cir_free=0.3, goal_distance=1.9) == (held, 1.0)


def test_pushing_drops_the_hold_and_uses_the_published_k_cir():
    held = PolicyState(True, 2.0, 1, 1.5, 4.0, 0)
    state, k = yield_or_push(held, 1.0, mode=PUSH, k_cir_free=0.3, goal_distance=1.9)
    assert (state.hold, k) == (False, 0.3)


@pytest.mark.parametrize("k", [-1.0, 0.5, 1.0])
def test_no_mode_changes_nothing(k):
    held = PolicyState(True, 2.0, 1, 1.5, 4.0, 0)
    assert yield_or_push(held, k, mode=NONE, k_cir_free=0.3, goal_distance=1.9) == (held, k)


def test_a_fresh_state_has_no_anchor_yet():
    assert math.isinf(StandstillState().x)


def test_a_deadlocked_robot_rocking_on_the_spot_draws_a_coin_by_default():
    """A robot turning on the spot in a deadlock rocks its centre back and forth by a
    few cm (swap4 with the Robotarium noise: 0.15-0.3 m of centre path, |v| ~0.05 m/s,
    in 3-6 s, yet no net motion). With the default ``still_distance`` that is still
    standing: the coin comes after ``still_time``, not whenever the rocking happens to
    stay within a smaller radius (2 cm: the clock restarted and the coin came 3 s late,
    the swap4 run took 16.7 s > its 15 s)."""
    from agents.direction import DEFAULT_CONFIG as cfg

    state, t = StandstillState(), 0.0
    while state.draws == 0 and t < 3 * cfg.still_time:
        t += DT
        # +-1.5 cm along the heading, +-0.8 cm across: up to 3.4 cm between two positions
        x, y = 0.015 * math.cos(2 * math.pi * t / 0.9), 0.008 * math.cos(2 * math.pi * t / 1.7)
        state = standstill_step(
            state, x=x, y=y, goal_distance=1.0, dt=DT, seed=7,
            still_distance=cfg.still_distance, still_time=cfg.still_time,
            yield_time=cfg.yield_time, goal_tolerance=cfg.still_goal_tolerance,
        )  # fmt: skip
    assert state.draws == 1 and t <= cfg.still_time + 2 * DT
