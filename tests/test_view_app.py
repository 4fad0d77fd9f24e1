"""The viewer's loop and clicks, on a real viser server (no browser)."""

from __future__ import annotations

from collections.abc import Iterator

import pytest

from schemas.helpers import pose_msg
from tools.viewer.app import Viewer
from tools.viewer.model import RunState


class FakeLive:
    def __init__(self) -> None:
        self.goals: list[tuple[str, float, float]] = []

    def publish_goal(self, robot: str, x: float, y: float) -> None:
        self.goals.append((robot, x, y))


@pytest.fixture(scope="module")
def server() -> Iterator[object]:
    import viser

    srv = viser.ViserServer(host="127.0.0.1", port=0, verbose=False)
    yield srv
    srv.stop()


def _state() -> RunState:
    state = RunState()
    for i in range(21):
        t = 0.5 * i
        state.ingest("r0", "pose", pose_msg(t, "world", 0.1 * t, 0.0, 0.0))
        state.ingest("r1", "pose", pose_msg(t, "world", 0.0, 2.0, 0.0))
    return state


DOWN = (0.0, 0.0, -1.0)


def test_a_live_click_on_the_floor_sends_the_selected_robots_goal_there(server):
    live = FakeLive()
    viewer = Viewer(server, _state(), title="t", live=live)
    viewer.step()
    assert viewer.click_floor((1.5, -1.0, 4.0), (0.0, 0.0, -2.0)) == "goal r0"
    assert live.goals == [("r0", 1.5, -1.0)]


def test_a_click_on_a_robot_selects_it_and_sends_no_goal(server):
    live = FakeLive()
    viewer = Viewer(server, _state(), title="t", live=live)
    viewer.step()
    assert viewer.click_floor((0.05, 2.05, 3.0), DOWN) == "select r1"
    assert viewer.panel.peek().selected == "r1" and live.goals == []


def test_a_click_in_a_replay_sends_nothing(server):
    viewer = Viewer(server, _state(), title="t")
    assert viewer.click_floor((3.0, 3.0, 3.0), DOWN) == ""


def test_a_ray_that_misses_the_floor_does_nothing(server):
    live = FakeLive()
    viewer = Viewer(server, _state(), title="t", live=live)
    assert viewer.click_floor((0.0, 0.0, 3.0), (0.0, 0.0, 1.0)) == ""
    assert live.goals == []


def test_the_replay_opens_at_the_start_time_and_stays_there_paused(server):
    viewer = Viewer(server, _state(), title="t", start_time=4.0, paused=True)
    for _ in range(3):
        viewer.step()
    assert viewer.t == 4.0


def test_moving_the_timeline_moves_the_shown_time(server):
    viewer = Viewer(server, _state(), title="t", paused=True)
    viewer.panel.controls.seek = 7.5
    viewer.step()
    assert viewer.t == 7.5


def test_the_start_time_is_kept_inside_the_log(server):
    viewer = Viewer(server, _state(), title="t", start_time=99.0, paused=True)
    assert viewer.t == 10.0


def test_live_the_shown_time_is_the_newest(server):
    viewer = Viewer(server, _state(), title="t", live=FakeLive())
    viewer.step()
    assert viewer.t == 10.0
