"""``zencbf report --holds``: every hold of a run from its log (:mod:`tools.log.holds`)."""

from __future__ import annotations

import doctest
import math

import numpy as np

from tools.log import holds
from tools.log.holds import hold_spans
from tools.log.runlog import RobotSeries


def series(flags, events, *, xs=None, goals=None, senses=None):
    """A robot on the x axis, goal (2, 0), one record a second with the hold ``flags``
    and ``events``; ``xs`` its x at each record."""
    n = len(flags)
    xs = list(range(n)) if xs is None else xs
    senses = [1] * n if senses is None else senses
    return RobotSeries(
        name="tb0",
        pose=np.array([[float(t), float(x), 0.0, 0.0] for t, x in enumerate(xs)]),
        filter=np.array(
            [
                [float(t), 1.0, float(h), 0, 0, 0, 0, sense]
                for t, (h, sense) in enumerate(zip(flags, senses, strict=True))
            ]
        ),
        mode=np.array(["hold" if h else "free" for h in flags], dtype=object),
        event=np.array(events, dtype=object),
        goal=(2.0, 0.0),
        goals=np.zeros((0, 3)) if goals is None else np.array(goals, dtype=float),
    )


def test_the_documented_example_runs():
    result = doctest.testmod(holds)
    assert result.failed == 0 and result.attempted > 0


def test_a_hold_spans_the_records_with_the_flag_set_and_names_its_end():
    s = series([0, 1, 1, 1, 0], ["", "hold", "", "", "clear"], xs=[0.0, 0.5, -0.5, 0.2, 0.4])
    (span,) = hold_spans(s)
    assert (span.start, span.end, span.duration, span.ended_by) == (1.0, 4.0, 3.0, "clear")
    assert span.start_distance == 1.5
    assert (span.closest, span.farthest) == (1.5, 2.5)
    assert (span.sense, span.mode, span.started_by) == (1, "hold", "hold")


def test_a_hold_turned_round_in_one_step_is_two_holds():
    s = series([0, 1, 1, 1, 1, 0], ["", "hold", "", "stall+hold", "", "progress"],
               senses=[1, 1, 1, -1, -1, -1])  # fmt: skip
    first, second = hold_spans(s)
    assert (first.start, first.end, first.ended_by, first.sense) == (1.0, 3.0, "stall", 1)
    assert (second.start, second.started_by, second.sense) == (3.0, "stall+hold", -1)
    assert (second.end, second.ended_by) == (5.0, "progress")


def test_a_hold_still_running_at_the_end_of_the_log_has_no_end():
    (span,) = hold_spans(series([0, 1, 1], ["", "hold", ""]))
    assert span.end is None and span.duration is None and span.ended_by == ""


def test_without_events_the_flag_alone_makes_the_holds():
    first, second = hold_spans(series([1, 0, 1, 1, 0], [""] * 5))
    assert (first.start, first.end, first.ended_by) == (0.0, 1.0, "")
    assert (second.start, second.end) == (2.0, 4.0)


def test_the_distance_is_to_the_goal_in_force_at_each_record():
    goals = [[0.0, 2.0, 0.0], [2.0, 10.0, 0.0]]  # the goal moves at t = 2 s
    (span,) = hold_spans(series([1, 1, 1, 1], ["hold", "", "", ""], goals=goals))
    assert span.start_distance == 2.0 and span.farthest == 8.0


def test_a_robot_without_records_has_no_holds():
    empty = RobotSeries(name="tb9")
    assert hold_spans(empty) == []


def test_the_table_lists_each_hold_and_counts_them():
    spans = {"tb0": hold_spans(series([0, 1, 1, 0], ["", "hold", "", "clear"]))}
    text = holds.format_spans(spans)
    assert "clear" in text and text.splitlines()[-1] == "1 hold(s) of 1 robot(s)"
    (row,) = holds.as_json(spans)["tb0"]
    assert row["duration"] == 2.0 and math.isfinite(row["start_distance"])
