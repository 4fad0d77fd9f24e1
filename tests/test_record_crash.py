"""`zencbf record` as its own process: SIGKILL keeps what was flushed, SIGTERM finalises.

Counts, not clocks: messages are published by number, and the test waits (printing how long)
until the recorder has flushed them, so a busy machine makes it slower, never wrong.
"""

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
from tools.log.recorder import seq_attachment

pytestmark = pytest.mark.stack  # starts recorder processes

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


def _publish_poses(session, count: int, first: int = 0, period: float = 0.01) -> list[float]:
    """Publish poses number ``first`` .. ``first + count - 1``, stamped ``i * period``, about
    ``period`` s apart; return each one's send time."""
    publisher = session.declare_publisher(KEY)
    deadline = time.monotonic() + 15.0  # until the recorder's subscription is known here
    while not publisher.matching_status.matching and time.monotonic() < deadline:
        time.sleep(0.01)
    sent = []
    for i in range(first, first + count):
        publisher.put(
            codec.encode(pose_msg(i * period, "world", 0, 0, 0)), attachment=seq_attachment(i)
        )
        sent.append(time.monotonic())
        time.sleep(period)
    return sent


def _wait_until_flushed(path: Path, count: int, timeout: float = 60.0) -> float:
    """Wait until the file holds ``count`` poses (read without seeking, as after a crash);
    return how long after the call that was (s)."""
    t0 = time.monotonic()
    while len(_stamps_readable_without_seeking(path)) < count:
        assert time.monotonic() - t0 < timeout, f"{count} poses not flushed within {timeout} s"
        time.sleep(0.05)
    return time.monotonic() - t0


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


def test_sigkill_leaves_a_file_readable_without_seeking_with_all_that_was_flushed(router, tmp_path):
    path = tmp_path / "killed.mcap"
    proc = _start_recorder(router, path)
    with client(router) as session:
        _publish_poses(session, 150)
        waited = _wait_until_flushed(path, 150)
        print(f"the last of 150 poses was on disk {waited:.3f} s after it was sent")
        _publish_poses(session, 50, first=150)
        proc.send_signal(signal.SIGKILL)  # while the last ones may still be on their way
    proc.wait(10)
    stamps = _stamps_readable_without_seeking(path)
    print(f"{len(stamps)} of 200 poses in the killed recorder's file")
    assert len(stamps) >= 150
    assert stamps == [i * 10_000_000 for i in range(len(stamps))]


def test_sigterm_finalises_the_file_with_index_and_summary(router, tmp_path):
    path = tmp_path / "stopped.mcap"
    proc = _start_recorder(router, path)
    with client(router) as session:
        sent = _publish_poses(session, 50)
        _wait_until_flushed(path, len(sent))  # all are in: SIGTERM must keep them and finalise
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
