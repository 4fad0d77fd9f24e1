"""A real swap4 run through the distributed stack, recorded by `zencbf run`, on each wire:
every message decodes with ROS 2 tools that know nothing of the project's codec, nothing
was lost (by the publishers' own sequence numbers), and on the ros2 wire the channels are
the ROS topics (`/tb0/scan`), as `ros2 bag record` names them."""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

import pytest
from mcap.reader import make_reader
from mcap_ros2.decoder import DecoderFactory
from rosbags.highlevel import AnyReader

from tools.log.mcap_read import LogReader
from tools.log.recorder import STATS_METADATA_NAME

pytestmark = pytest.mark.stack


@pytest.fixture(scope="module", params=["bridge", "ros2"])
def swap4(request, tmp_path_factory) -> tuple[Path, dict]:
    """(log, the run's own summary) of one swap4 run on each wire."""
    tmp = tmp_path_factory.mktemp("swap4")
    log, summary = tmp / "swap4.mcap", tmp / "summary.json"
    cmd = [sys.executable, "-m", "tools.cli", "run", "swap4", "--quiet", "--record", str(log)]
    cmd += ["--runs-dir", str(tmp), "--summary", str(summary), "--wire", request.param]
    done = subprocess.run(cmd, capture_output=True, text=True, timeout=120)
    assert done.returncode == 0, done.stdout + done.stderr
    return log, json.loads(summary.read_text())


def test_every_message_of_a_swap4_run_decodes_with_mcap_ros2(swap4):
    log, _summary = swap4
    with open(log, "rb") as f:
        reader = make_reader(f, decoder_factories=[DecoderFactory()])
        decoded = sum(1 for _ in reader.iter_decoded_messages())
        f.seek(0)
        total = make_reader(f).get_summary().statistics.message_count
    assert decoded == total > 1000


def test_every_message_of_a_swap4_run_decodes_with_rosbags(swap4):
    log, _summary = swap4
    topics = set()
    with AnyReader([log]) as reader:
        n = 0
        for connection, _t, raw in reader.messages():
            reader.deserialize(raw, connection.msgtype)
            topics.add(connection.topic)
            n += 1
    assert n == sum(1 for _ in LogReader(log).messages())
    name = "/tb{i}/{t}" if _wire(log) == "ros2" else "zencbf/tb{i}/{t}"
    robot_topics = ("scan", "pose", "goal", "cmd_vel", "filter")
    assert {name.format(i=i, t=t) for i in range(4) for t in robot_topics} <= topics
    if _wire(log) == "ros2":
        assert {"/clock", "/tf", "/zencbf/events", "/zencbf/map"} <= topics


def _wire(log: Path) -> str:
    return LogReader(log).read_all_metadata()["zencbf"].get("wire", "bridge")


def test_a_swap4_run_loses_no_message(swap4):
    log, _summary = swap4
    topics = json.loads(LogReader(log).read_all_metadata()[STATS_METADATA_NAME]["topics"])
    assert all(t["missing"] == 0 for t in topics.values()), topics
    assert all(t["without_seq"] == 0 for t in topics.values())
    # rmw_zenoh numbers a publisher's samples from 1, the bridge wire from 0 (a topic whose
    # first samples went out before the recorder subscribed starts later)
    first = 1 if _wire(log) == "ros2" else 0
    for t in topics.values():
        assert t["first_seq"] >= first and t["restarts"] == 0, t
        assert t["last_seq"] - t["first_seq"] + 1 == t["received"], t


def test_the_viewer_and_the_plots_read_the_log(swap4):
    from tools.viewer.log_source import load_log

    log, _summary = swap4
    loaded = load_log(log)
    assert sorted(loaded.state.robots) == [f"tb{i}" for i in range(4)]


@pytest.mark.parametrize("onto", [None, "bridge", "ros2"])
def test_a_log_replays_onto_either_wire(swap4, peer_session, onto):
    """By default onto the keys it was recorded from; with ``wire`` onto the other's."""
    import math
    import threading
    import time

    from schemas.ros2.attachment import decode_attachment
    from schemas.wire import Ros2Wire
    from tools.log.replay import replay

    log, _summary = swap4
    got: dict[str, list] = {}
    lock = threading.Lock()

    def on_sample(sample) -> None:
        att = sample.attachment
        with lock:
            got.setdefault(str(sample.key_expr), []).append(None if att is None else att.to_bytes())

    ros2 = (onto or _wire(log)) == "ros2"
    sub = peer_session.declare_subscriber("0/**" if ros2 else "zencbf/**", on_sample)
    result = replay(str(log), peer_session, speed=math.inf, wire=onto)
    key = Ros2Wire().robot_key("tb0", "scan") if ros2 else "zencbf/tb0/scan"
    deadline = time.monotonic() + 10.0  # local delivery may trail the last put a little
    while len(got.get(key, [])) < result.published.get(key, 0) and time.monotonic() < deadline:
        time.sleep(0.01)
    sub.undeclare()
    assert result.published[key] > 10
    assert len(got.get(key, [])) == result.published[key], sorted(got)[:5]
    if ros2:  # from a publisher of its own: rmw_zenoh's attachment, numbered from 1
        assert [decode_attachment(a).seq for a in got[key]] == list(range(1, len(got[key]) + 1))
    else:
        assert all(len(a) == 8 for a in got[key])
