"""A real swap4 run through the distributed stack, recorded by `zencbf run`: every message
decodes with ROS 2 tools that know nothing of the project's codec, and nothing was lost."""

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


@pytest.fixture(scope="module")
def swap4(tmp_path_factory) -> tuple[Path, dict]:
    """(log, the run's own summary) of one swap4 run."""
    tmp = tmp_path_factory.mktemp("swap4")
    log, summary = tmp / "swap4.mcap", tmp / "summary.json"
    cmd = [sys.executable, "-m", "tools.cli", "run", "swap4", "--quiet", "--record", str(log)]
    cmd += ["--runs-dir", str(tmp), "--summary", str(summary)]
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
    assert {f"zencbf/tb{i}/{t}" for i in range(4) for t in ("scan", "pose", "filter")} <= topics


def test_a_swap4_run_loses_no_message(swap4):
    log, _summary = swap4
    topics = json.loads(LogReader(log).read_all_metadata()[STATS_METADATA_NAME]["topics"])
    assert all(t["missing"] == 0 for t in topics.values()), topics
    assert all(t["without_seq"] == 0 for t in topics.values())
