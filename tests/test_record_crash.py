"""`zencbf record` as its own process: SIGKILL loses at most 1 s, SIGTERM finalises."""

from __future__ import annotations

import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest
from mcap.exceptions import EndOfFile
from mcap.reader import NonSeekingReader, make_reader
from test_record_support import client, running_router

from schemas import codec
from schemas.keys import pose_msg
from tools.recorder import seq_attachment

KEY = "zencbf/tb0/pose"


@pytest.fixture
def router():
    with running_router() as endpoint:
        yield endpoint


def _start_recorder(endpoint: str, path: Path) -> subprocess.Popen:
    proc = subprocess.Popen(
        # on the bridge wire: the test publishes its key and 8-byte sequence numbers itself
        [sys.executable, "-m", "tools.cli", "record", "-o", str(path), "--connect", endpoint]
        + ["--wire", "bridge"],
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
    )
    line = proc.stdout.readline()  # printed once the subscriber is declared
    assert line.startswith("recording"), line + proc.stderr.read()
    time.sleep(0.5)  # the subscription reaches the router
    return proc


def _publish_poses(session, seconds: float, period: float = 0.01) -> list[float]:
    """Publish poses stamped 0, period, ... for ``seconds``; return each one's send time."""
    publisher = session.declare_publisher(KEY)
    deadline = time.monotonic() + 15.0  # until the recorder's subscription is known here
    while not publisher.matching_status.matching and time.monotonic() < deadline:
        time.sleep(0.01)
    sent = []
    t0 = time.monotonic()
    i = 0
    while time.monotonic() - t0 < seconds:
        publisher.put(
            codec.encode(pose_msg(i * period, "world", 0, 0, 0)), attachment=seq_attachment(i)
        )
        sent.append(time.monotonic())
        i += 1
        time.sleep(period)
    return sent


def _stamps_readable_without_seeking(path: Path) -> list[int]:
    stamps = []
    with open(path, "rb") as f:
        try:
            for _schema, channel, message in NonSeekingReader(f).iter_messages(
                log_time_order=False
            ):
                if channel.topic == KEY:
                    stamps.append(message.publish_time)
        except EndOfFile:
            pass  # no footer: the writer was killed; everything before it was read
    return stamps


def test_sigkill_leaves_a_file_readable_without_seeking_missing_at_most_one_second(
    router, tmp_path
):
    path = tmp_path / "killed.mcap"
    proc = _start_recorder(router, path)
    with client(router) as session:
        sent = _publish_poses(session, 2.5)
        proc.send_signal(signal.SIGKILL)
        killed_at = time.monotonic()
    proc.wait(10)
    stamps = _stamps_readable_without_seeking(path)
    published_before_last_second = sum(1 for t in sent if t < killed_at - 1.0)
    assert published_before_last_second > 100
    assert len(stamps) >= published_before_last_second
    assert stamps == [i * 10_000_000 for i in range(len(stamps))]


def test_sigterm_finalises_the_file_with_index_and_summary(router, tmp_path):
    path = tmp_path / "stopped.mcap"
    proc = _start_recorder(router, path)
    with client(router) as session:
        sent = _publish_poses(session, 0.5)
        time.sleep(0.3)
        proc.send_signal(signal.SIGTERM)
        out, err = proc.communicate(timeout=20)
    assert proc.returncode == 0, err
    with open(path, "rb") as f:
        reader = make_reader(f)
        summary = reader.get_summary()
        assert summary is not None and summary.chunk_indexes
        counts = {
            summary.channels[c].topic: n
            for c, n in summary.statistics.channel_message_counts.items()
        }
        assert counts[KEY] == len(sent)
        assert len(list(reader.iter_messages(topics=[KEY]))) == len(sent)
    assert KEY in out  # the accounting table
