"""Absurd values at the recorder and the viewer: the recorder keeps the wire bytes but counts
them and derives no transform from them; the viewer does not show them (the last good stays)."""

from __future__ import annotations

import math

from mcap.reader import make_reader

from schemas.codec import encode
from schemas.helpers import point_msg, pose_msg, scan_msg, twist_msg
from tools.log.recorder import TF_TOPIC, LogWriter
from tools.viewer.live_source import LiveSource

NAN = float("nan")


def _scan(frame: str, ranges) -> bytes:
    return encode(
        scan_msg(
            0.0,
            frame,
            ranges,
            angle_min=0.0,
            angle_increment=math.radians(1),
            range_min=0.0,
            range_max=0.5,
        )
    )


def test_the_recorder_keeps_absurd_messages_counts_them_and_derives_no_transform(tmp_path, capsys):
    path = tmp_path / "absurd.mcap"
    with LogWriter(path) as w:
        w.write("zencbf/tb0/pose", encode(pose_msg(0.0, "world", 1.0, 0.0, 0.0)), log_time=1)
        w.write("zencbf/tb0/pose", encode(pose_msg(0.0, "world", NAN, 0.0, 0.0)), log_time=2)
        w.write("zencbf/tb0/pose", encode(pose_msg(0.0, "world", -1e308, 0.0, 0.0)), log_time=3)
        w.write("zencbf/tb0/goal", encode(point_msg(0.0, "world", NAN, 0.0)), log_time=4)
        w.write("zencbf/tb0/scan", _scan("tb0", [-1.0] * 360), log_time=5)
        w.write("zencbf/tb0/cmd_vel", encode(twist_msg(0.0, "tb1", 0.0, 0.0)), log_time=6)
        w.write("zencbf/tb0/cmd_vel", encode(twist_msg(0.0, "tb0", 0.1, 0.0)), log_time=7)
        stats = {k: s.absurd for k, s in w.stats().items()}
    assert stats == {
        "zencbf/tb0/pose": 2,
        "zencbf/tb0/goal": 1,
        "zencbf/tb0/scan": 1,
        "zencbf/tb0/cmd_vel": 1,
    }
    with open(path, "rb") as f:
        topics = [c.topic for _, c, _ in make_reader(f).iter_messages()]
    assert topics.count("zencbf/tb0/pose") == 3  # the wire as it came
    assert topics.count(TF_TOPIC) == 1  # from the good pose only
    err = capsys.readouterr().err
    assert "zencbf/tb0/pose: pose.position.x = nan is not finite" in err
    assert err.count("absurd message on zencbf/tb0/pose") == 1


def test_the_viewer_does_not_show_absurd_values(peer_session, capsys):
    live = LiveSource(peer_session, "absurdview")
    good = encode(pose_msg(0.0, "world", 1.0, 0.5, 0.0))
    for payload in (good, encode(pose_msg(0.02, "world", NAN, 0.0, 0.0))):
        live._latest["absurdview/tb0/pose"] = ("tb0", "pose", payload)
        live.drain()
    live._queued.append(("tb0", "goal", encode(point_msg(0.0, "world", -1e308, 0.0))))
    live._latest["absurdview/tb0/scan"] = ("tb0", "scan", _scan("tb1", [0.3] * 360))
    live.drain()
    assert live.absurd == {"pose": 1, "goal": 1, "scan": 1}
    (view,) = live.state.snapshot(live.state.latest_time()).robots
    assert (view.name, view.x, view.y, view.goal) == ("tb0", 1.0, 0.5, None)
    assert "not showing a pose of tb0: pose.position.x = nan" in capsys.readouterr().err
