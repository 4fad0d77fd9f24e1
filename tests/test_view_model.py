"""The viewer's model: filter states, modes and their colours, scan geometry, time lookup,
per-robot status."""

from __future__ import annotations

import math

import numpy as np
import pytest

from agents.policy import MODES
from schemas.helpers import header, point_msg, pose_msg
from schemas.messages import Clock, FilterRecord, LaserScan, Time, WorldEvent
from tools.viewer.model import (
    ACTIVE,
    CIRCULATING,
    FREE,
    HOLDING,
    UNKNOWN,
    RunState,
    ScanRecord,
    filter_state,
    natural_key,
    scan_points,
)
from tools.viewer.panel import legend_html
from tools.viewer.scene import MODE_COLORS, STATE_COLORS, body_color
from tools.viewer.series import Series, Stamped

U = np.array([0.1, 0.0])


def _state(**kw):
    base = dict(hold=False, k_sts=0.0, status="solved", u=U, u_nom=U, bound=0.2)
    return filter_state(**{**base, **kw})


def test_a_held_circulation_is_holding_whatever_else_holds():
    assert _state(hold=True, k_sts=0.1, u=np.zeros(2)) == HOLDING


def test_a_positive_k_sts_is_circulating():
    assert _state(k_sts=0.05) == CIRCULATING


def test_no_obstacle_is_free():
    assert _state(status="no_obstacle", u=np.zeros(2)) == FREE


def test_an_input_changed_by_the_cbf_is_active():
    assert _state(u=np.array([0.05, 0.02])) == ACTIVE


def test_clipping_to_the_input_bound_alone_is_not_cbf_activity():
    assert _state(u_nom=np.array([0.5, 0.0]), u=np.array([0.2, 0.0]), bound=0.2) == FREE


def test_scan_points_put_ray_j_at_yaw_plus_angle_min_plus_j_increments():
    scan = ScanRecord(
        angle_min=0.0,
        increment=math.pi / 2,
        range_max=1.0,
        ranges=np.array([0.5, 1.0, 0.25, np.inf], np.float32),
    )
    pts = scan_points(scan, 1.0, 2.0, math.pi / 2)
    # ray 0 along +y (yaw), ray 1 = no return (range_max), ray 2 along -y, ray 3 not finite
    np.testing.assert_allclose(pts, [[1.0, 2.5], [1.0, 1.75]], atol=1e-6)


def test_series_at_gives_the_last_row_not_after_t():
    s = Series(1)
    for t in (0.0, 1.0, 2.0):
        s.append(t, (10 * t,))
    assert s.at(1.5)[1] == 10.0
    assert s.at(-0.1) is None
    assert len(s.window(0.5, 2.0)) == 2


def test_series_drops_a_row_older_than_the_last():
    s = Series(1)
    s.append(1.0, (1.0,))
    assert not s.append(0.5, (2.0,))
    assert len(s) == 1


def test_stamped_keep_last_forgets_the_oldest():
    s = Stamped()
    for t in range(5):
        s.append(float(t), t)
    s.keep_last(2)
    assert s.at(10.0) == (4.0, 4) and s.at(2.5) is None


def test_robots_are_listed_in_natural_order():
    assert sorted(["tb10", "tb2", "tb1"], key=natural_key) == ["tb1", "tb2", "tb10"]


def _event(t: float, kind: str, robot: str = "r0", x: float = 0.0, y: float = 0.0) -> WorldEvent:
    return WorldEvent(header=header(t, "world"), kind=kind, robot=robot, x=x, y=y)


def _filter(t: float, **kw) -> FilterRecord:
    rec = FilterRecord(header=header(t, "r0"), status="solved", u=U.copy(), u_nom=U.copy())
    for k, v in kw.items():
        setattr(rec, k, v)
    return rec


def _moving_robot(state: RunState, until: float = 5.0, dt: float = 0.1) -> None:
    for i in range(int(until / dt) + 1):
        t = i * dt
        state.ingest("r0", "pose", pose_msg(t, "world", 0.1 * t, 0.0, 0.0))


def test_the_snapshot_shows_the_pose_at_the_asked_time():
    state = RunState()
    _moving_robot(state)
    (r,) = state.snapshot(2.0).robots
    assert r.x == pytest.approx(0.2) and r.speed == pytest.approx(0.1)


def test_a_robot_without_filter_records_has_no_filter_state():
    state = RunState()
    _moving_robot(state)
    assert state.snapshot(1.0).robots[0].state == UNKNOWN


def test_the_filter_state_is_that_of_the_latest_record():
    state = RunState()
    _moving_robot(state)
    state.ingest("r0", "filter", _filter(1.0, k_sts=0.1))
    state.ingest("r0", "filter", _filter(2.0, hold=True))
    assert state.snapshot(1.5).robots[0].state == CIRCULATING
    assert state.snapshot(2.5).robots[0].state == HOLDING


def test_a_goal_reached_is_reported_until_the_goal_changes():
    state = RunState()
    _moving_robot(state)
    state.ingest("world", "events", _event(1.0, "goal_reached"))
    state.ingest("world", "events", _event(3.0, "goal_changed", x=2.0, y=1.0))
    assert state.snapshot(2.0).robots[0].status == "reached"
    r = state.snapshot(3.5).robots[0]
    assert not r.reached and r.goal == (2.0, 1.0)


def test_a_lost_agent_is_reported_until_it_joins_again():
    state = RunState()
    _moving_robot(state)
    state.ingest("world", "events", _event(1.0, "agent_lost"))
    state.ingest("world", "events", _event(2.0, "agent_joined"))
    assert state.snapshot(1.5).robots[0].status == "agent lost"
    assert not state.snapshot(2.5).robots[0].lost


def test_a_robot_that_does_not_move_for_five_seconds_is_stuck_as_the_world_decides():
    state = RunState()
    for i in range(80):
        state.ingest("r0", "pose", pose_msg(0.1 * i, "world", 0.0, 0.0, 0.0))
    assert not state.snapshot(4.0).robots[0].stuck
    assert state.snapshot(7.9).robots[0].status == "stuck"


def test_contacts_appear_once_they_happened():
    state = RunState()
    _moving_robot(state)
    state.ingest("world", "events", _event(2.0, "contact_start", x=0.3, y=0.4))
    assert len(state.snapshot(1.0).contacts) == 0
    np.testing.assert_allclose(state.snapshot(2.0).contacts, [[0.3, 0.4]])


def test_the_latest_goal_message_is_the_goal_shown():
    state = RunState()
    _moving_robot(state)
    state.ingest("r0", "goal", point_msg(1.0, "world", 3.0, -1.0))
    assert state.snapshot(0.5).robots[0].goal is None
    assert state.snapshot(1.0).robots[0].goal == (3.0, -1.0)


def test_lidar_returns_are_placed_with_the_pose_the_scan_was_taken_from():
    state = RunState()
    _moving_robot(state)
    scan = LaserScan(
        header=header(1.0, "r0"),
        angle_min=0.0,
        angle_increment=0.1,
        range_max=1.0,
        ranges=np.array([0.5], np.float32),
    )
    state.ingest("r0", "scan", scan)
    r = state.snapshot(1.55).robots[0]
    np.testing.assert_allclose(r.returns, [[0.1 + 0.5, 0.0]], atol=1e-6)
    assert r.closest == pytest.approx(0.5)


def test_history_gives_the_plotted_series_of_one_robot():
    state = RunState()
    _moving_robot(state)
    for i in range(10):
        state.ingest("r0", "filter", _filter(0.5 * i, k_cir=0.1 * i))
    h = state.history("r0", 4.5, window_s=2.0)
    np.testing.assert_allclose(h["t_filter"], [2.5, 3.0, 3.5, 4.0, 4.5])
    np.testing.assert_allclose(h["k_cir"], [0.5, 0.6, 0.7, 0.8, 0.9])


def test_the_clock_moves_the_latest_time_live():
    state = RunState()
    state.ingest("world", "clock", Clock(clock=Time.from_sec(7.25)))
    assert state.latest_time() == pytest.approx(7.25)


# ---- the controller's mode (the body colour) -----------------------------------------


def test_the_mode_shown_is_that_of_the_latest_record_and_colours_the_body():
    state = RunState()
    _moving_robot(state)
    state.ingest("r0", "filter", _filter(1.0, mode="free", sense=1))
    state.ingest("r0", "filter", _filter(2.0, mode="hold", sense=-1, hold=True))
    state.ingest("r0", "filter", _filter(3.0, mode="escape", sense=1, hold=True))
    views = [state.snapshot(t).robots[0] for t in (1.5, 2.5, 3.5)]
    assert [(r.mode, r.sense) for r in views] == [("free", 1), ("hold", -1), ("escape", 1)]
    assert [body_color(r) for r in views] == [MODE_COLORS[m] for m in ("free", "hold", "escape")]


def test_a_robot_whose_controller_reports_no_mode_keeps_its_filter_state_colour():
    state = RunState()
    _moving_robot(state)
    state.ingest("r0", "filter", _filter(1.0, hold=True))  # mode "", sense 0: not reported
    (r,) = state.snapshot(1.5).robots
    assert (r.mode, r.sense, r.state) == ("", 0, HOLDING)
    assert body_color(r) == STATE_COLORS[HOLDING]


def test_a_mode_the_palette_does_not_know_keeps_the_filter_state_colour():
    state = RunState()
    _moving_robot(state)
    state.ingest("r0", "filter", _filter(1.0, mode="my_own_mode", k_sts=0.1))
    (r,) = state.snapshot(1.5).robots
    assert r.mode == "my_own_mode" and body_color(r) == STATE_COLORS[CIRCULATING]


def test_every_ce_cbf_mode_has_its_own_colour_and_the_legend_names_it():
    assert set(MODE_COLORS) == set(MODES)
    colours = list(MODE_COLORS.values()) + list(STATE_COLORS.values())
    assert len(set(colours)) == len(colours)
    legend = legend_html()
    for mode, colour in MODE_COLORS.items():
        assert f"rgb{colour}" in legend and mode in legend
