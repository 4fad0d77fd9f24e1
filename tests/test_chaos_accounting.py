"""zencbf chaos's check of a recording's loss accounting (no processes)."""

from __future__ import annotations

from schemas.codec import encode
from schemas.helpers import pose_msg
from tools.log.recorder import LogWriter
from tools.net.chaos import check_accounting

KEY = "zencbf/tb0/pose"


def _pose(i: int) -> bytes:
    return encode(pose_msg(0.02 * i, "world", 0.0, 0.0, 0.0))


def test_gaps_late_messages_and_restarts_are_accounted_for(tmp_path):
    path = tmp_path / "ok.mcap"
    with LogWriter(path) as w:
        for t, seq in enumerate([0, 1, 2, 5, 3, 6, 9]):  # 4, 7, 8 lost; 3 late
            w.write(KEY, _pose(seq), log_time=t + 1, seq=seq)
        for t, seq in enumerate([0, 1]):  # another publisher's key, restarted
            w.write("zencbf/tb0/cmd_vel", _pose(seq), log_time=t + 20, seq=seq)
        w.write("zencbf/tb0/cmd_vel", _pose(0), log_time=30, seq=0)
    assert check_accounting(path) == ([], 2, 1)


def test_a_file_without_accounting_is_reported(tmp_path):
    path = tmp_path / "killed.mcap"
    w = LogWriter(path)
    w.write(KEY, _pose(0), log_time=1, seq=0)
    w.flush()  # killed here: no accounting record, no summary
    problems, _, _ = check_accounting(path)
    assert problems and "no accounting record" in problems[0]
