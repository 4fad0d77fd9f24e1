"""A run's outcome, defined once (world/outcome.py): stalls, failures, circulation, slowdown."""

from __future__ import annotations

import math

import numpy as np
import pytest

from world import outcome
from world.outcome import RobotBook, StallWatch, classify, is_circulating

DT = 0.02


def _first_stall(xs: list[float]) -> float | None:
    """Push a robot's x positions (one per tick); the first tick time it stood still."""
    watch, book = StallWatch(1, DT), RobotBook()
    for k, x in enumerate(xs):
        watch.push(np.array([[x, 0.0]]))
        moved = watch.moved()
        if moved is not None:
            book.watch(k * DT, moved[0], None)
    return book.deadlock_at


def _moving_then_still(moving_s: float, still_s: float, speed: float = 0.1) -> list[float]:
    n_move, n_still = round(moving_s / DT), round(still_s / DT)
    xs = [k * speed * DT for k in range(n_move + 1)]
    return xs + [xs[-1]] * n_still


def test_a_stall_is_first_flagged_5_s_after_the_robot_stopped():
    assert _first_stall(_moving_then_still(10.0, 8.0)) == pytest.approx(10.0 + 4.5, abs=0.03)


def test_dithering_in_place_is_a_stall():
    assert _first_stall([0.02 * (k % 2) for k in range(400)]) == pytest.approx(outcome.STILL_FOR)


def test_driving_at_2_cm_per_s_is_no_stall():
    assert _first_stall([k * 0.02 * DT for k in range(600)]) is None


def test_no_stall_is_known_before_one_whole_window():
    watch = StallWatch(2, DT)
    for _ in range(watch.window):
        watch.push(np.zeros((2, 2)))
    assert watch.moved() is None
    watch.push(np.zeros((2, 2)))
    assert watch.moved().tolist() == [0.0, 0.0]


def test_a_robot_that_reached_its_goal_never_stalls():
    book = RobotBook()
    assert not book.watch(7.0, 0.0, reached_at=3.0) and book.deadlock_at is None


def test_standing_still_at_the_end_away_from_the_goal_is_a_deadlock():
    assert classify(reached=False, stalled=True, moved_last=0.0, circulating_at_end=True) == (
        "deadlock"
    )


def test_moving_and_circulating_at_the_end_is_a_livelock_even_after_a_stall():
    assert classify(reached=False, stalled=True, moved_last=0.4, circulating_at_end=True) == (
        "livelock"
    )


def test_a_robot_that_stalled_once_and_drives_on_without_circulating_is_deadlocked():
    assert classify(reached=False, stalled=True, moved_last=0.4, circulating_at_end=False) == (
        "deadlock"
    )


def test_a_robot_still_driving_when_time_ran_out_is_late():
    assert classify(reached=False, stalled=False, moved_last=0.4, circulating_at_end=False) == (
        "late"
    )


def test_a_robot_at_its_goal_has_no_failure():
    assert classify(reached=True, stalled=True, moved_last=0.0, circulating_at_end=True) is None


def test_a_step_circulates_when_held_or_its_circulation_bound_is_positive():
    assert is_circulating(True, -1.0) and is_circulating(False, 0.01)
    assert not is_circulating(False, 0.0)


def test_a_controller_without_a_circulation_row_never_circulates():
    assert not is_circulating(False, math.nan)


def _records(book: RobotBook, n: int, *, k_sts: float, reached_at: float | None = None) -> None:
    for k in range(n):
        book.add_record(
            stamp=k * DT,
            variant="x",
            hold=False,
            k_sts=k_sts,
            speed=0.1,
            nominal_speed=0.2,
            status="solved",
            period=DT,
            reached_at=reached_at,
        )


def test_circulation_time_adds_up_the_circulating_steps():
    book = RobotBook()
    _records(book, 50, k_sts=0.1)
    assert book.circulation_s == pytest.approx(1.0) and book.circulating


def test_slowdown_counts_only_the_steps_before_the_goal():
    book = RobotBook()
    _records(book, 100, k_sts=math.nan, reached_at=1.0)
    entry = outcome.robot_summary(
        "tb0",
        book,
        t_reach=1.0,
        final_distance=0.0,
        min_clearance=0.3,
        obstacle_contacts=0,
        robot_contacts=0,
        path_length=1.0,
        moved_last=0.0,
    )
    assert entry["slowdown"] == pytest.approx(0.5)
    assert book.sum_u == pytest.approx(0.1 * 50)
    assert entry["failure"] is None and not entry["deadlock"]


def test_steps_without_reported_speeds_are_left_out_of_the_slowdown():
    book = RobotBook()
    book.add_record(
        stamp=0.0,
        variant="mine",
        hold=False,
        k_sts=math.nan,
        speed=math.nan,
        nominal_speed=math.nan,
        status="ok",
        period=DT,
        reached_at=None,
    )
    assert book.sum_u == 0.0 and book.sum_u_nom == 0.0


def test_controller_faults_are_counted_from_the_record_status():
    book = RobotBook()
    for status in (*outcome.FAULT_STATUSES, "solved"):
        book.add_record(
            stamp=0.0,
            variant="mine",
            hold=False,
            k_sts=0.0,
            speed=0.0,
            nominal_speed=0.0,
            status=status,
            period=DT,
            reached_at=None,
        )
    assert book.controller_faults == 3


# ---- smoothness -------------------------------------------------------------------


def _commands(book: RobotBook, rows: list[tuple[float, float]], reached_at=None) -> None:
    for k, (v, w) in enumerate(rows):
        book.add_command(t=k * DT, v=v, omega=w, period=DT, reached_at=reached_at)


def test_a_constant_command_changes_once_from_rest():
    book = RobotBook()
    _commands(book, [(0.1, 0.0)] * 100)
    s = outcome.smoothness([book.smooth])
    assert s["dv_per_step"] == pytest.approx(0.1 / 100)
    assert s["dv_per_s"] == pytest.approx(0.1 / 2.0)
    assert s["domega_per_s"] == 0.0
    # acceleration 5 m/s^2 for one tick, then 0: jerks of +-250 m/s^3 over 100 ticks
    assert s["jerk_rms"] == pytest.approx(math.sqrt(2 * 250.0**2 / 100))
    assert s["steps"] == 100 and s["command_s"] == pytest.approx(2.0)


def test_a_turn_rate_that_flips_every_tick_changes_by_twice_its_size():
    book = RobotBook()
    _commands(book, [(0.1, 1.0 if k % 2 else -1.0) for k in range(200)])
    s = outcome.smoothness([book.smooth])
    assert s["domega_per_step"] == pytest.approx((1.0 + 2.0 * 199) / 200)
    # d omega / dt = +-100 rad/s^2 flipping every tick: jerks of 1e4 rad/s^3
    assert s["angular_jerk_rms"] == pytest.approx(1e4, rel=0.01)


def test_commands_after_the_goal_are_not_counted():
    book = RobotBook()
    _commands(book, [(0.1, 0.0)] * 50 + [(0.0, 3.0)] * 50, reached_at=50 * DT)
    s = outcome.smoothness([book.smooth])
    assert s["steps"] == 50 and s["domega_per_step"] == 0.0


def test_hold_switches_are_counted_per_robot_minute_of_records():
    book = RobotBook()
    for k in range(100):
        book.add_record(
            stamp=k * DT,
            variant="x",
            hold=k % 10 < 5,
            k_sts=0.0,
            speed=0.1,
            nominal_speed=0.1,
            status="solved",
            period=DT,
            reached_at=None,
        )
    s = outcome.smoothness([book.smooth])
    assert s["hold_switches"] == 19
    assert s["hold_switches_per_min"] == pytest.approx(19 / 2.0 * 60)


def test_mode_switches_are_counted_as_hold_switches_are_and_unreported_modes_left_out():
    """One rule for both (Smoothness.add_record): records before the goal, in stamp order;
    a record without a mode neither switches nor counts towards the minutes."""
    book = RobotBook()
    modes = ["free"] * 10 + ["hold"] * 10 + [""] * 10 + ["hold"] * 10 + ["yield"] * 10
    for k, mode in enumerate(modes):
        book.add_record(
            stamp=k * DT, variant="x", hold=mode == "hold", k_sts=0.0, speed=0.1,
            nominal_speed=0.1, status="solved", period=DT, reached_at=45 * DT, mode=mode,
        )  # fmt: skip
    s = outcome.smoothness([book.smooth])
    assert s["mode_switches"] == 2  # free -> hold, hold -> yield; the gap is no mode
    assert s["mode_s"] == pytest.approx(35 * DT)  # 45 records before the goal, 10 without
    assert s["mode_switches_per_min"] == pytest.approx(2 / (35 * DT) * 60)
    assert s["hold_switches"] == 4  # on, off (the gap), on, off (the yield)
    quiet = RobotBook()
    quiet.add_record(
        stamp=0.0, variant="x", hold=False, k_sts=0.0, speed=0.1, nominal_speed=0.1,
        status="solved", period=DT, reached_at=None,
    )  # fmt: skip
    assert outcome.smoothness([quiet.smooth])["mode_switches_per_min"] is None


def test_a_record_arriving_late_does_not_count_as_a_switch():
    book = RobotBook()
    for stamp, hold in ((0.0, False), (0.04, False), (0.02, True)):
        book.add_record(
            stamp=stamp,
            variant="x",
            hold=hold,
            k_sts=0.0,
            speed=0.1,
            nominal_speed=0.1,
            status="solved",
            period=DT,
            reached_at=None,
        )
    assert book.smooth.hold_switches == 0


def test_pooled_smoothness_weighs_every_tick_the_same():
    a, b, both = RobotBook(), RobotBook(), RobotBook()
    rows_a = [(0.1, 0.5 * (k % 3)) for k in range(60)]
    rows_b = [(0.05 * (k % 2), 0.0) for k in range(140)]
    _commands(a, rows_a)
    _commands(b, rows_b)
    entries = [{"smoothness": outcome.smoothness([x.smooth])} for x in (a, b)]
    pooled = outcome.pooled_smoothness(entries)
    direct = outcome.smoothness([a.smooth, b.smooth])
    for key, value in direct.items():
        assert pooled[key] == pytest.approx(value), key
    _commands(both, rows_a)
    assert outcome.smoothness([both.smooth])["dv_per_step"] == pytest.approx(
        outcome.smoothness([a.smooth])["dv_per_step"]
    )


def test_a_period_of_zero_is_refused():
    with pytest.raises(ValueError, match="period"):
        RobotBook().add_command(t=0.0, v=0.0, omega=0.0, period=0.0, reached_at=None)


def test_a_non_finite_command_counts_as_the_zero_the_world_applies():
    book = RobotBook()
    _commands(book, [(0.1, 0.0), (math.nan, 1.0), (0.1, math.inf)])
    s = outcome.smoothness([book.smooth])
    # rest -> 0.1 -> 0 (the NaN row) -> 0 (the inf row): the whole row is zeroed
    assert s["dv_per_step"] == pytest.approx(0.2 / 3) and s["domega_per_step"] == 0.0
