"""`zencbf recover` turns an unfinished log into a complete, indexed one."""

from __future__ import annotations

import time
from pathlib import Path

import pytest
from mcap.reader import make_reader

from tools.bench.record import synthetic_run
from tools.cli import main as cli
from tools.log.mcap_read import EmptyLogError, LogReader
from tools.log.recorder import METADATA_NAME, LogWriter
from tools.log.recover import recover


def _unfinished_log(path: Path, steps: int = 200) -> list[tuple[str, bytes]]:
    """A log whose writer flushed but never finished (as after SIGKILL), torn mid-record."""
    sent = list(synthetic_run(robots=2, steps=steps))
    writer = LogWriter(path, metadata={"run": "{}"})
    for key, payload in sent:
        writer.write(key, payload, log_time=time.time_ns())
    writer.flush()
    writer._file.close()  # abandon it: no summary, no footer
    with open(path, "ab") as f:
        f.write(b"\x05" + bytes(20))  # a torn record at the end
    return sent


def test_recovered_file_opens_with_a_seeking_reader_and_has_every_readable_message(tmp_path):
    broken, fixed = tmp_path / "broken.mcap", tmp_path / "fixed.mcap"
    sent = _unfinished_log(broken)
    result = recover(broken, fixed)
    with open(fixed, "rb") as f:
        reader = make_reader(f)
        summary = reader.get_summary()
        assert summary is not None and summary.chunk_indexes
        topics = [(ch.topic, m.data) for _s, ch, m in reader.iter_messages(log_time_order=False)]
    wire = [t for t in topics if not t[0].startswith("/")]
    assert wire == sent
    assert result.messages == len(topics)
    assert not result.source_complete


def test_recovery_keeps_metadata_times_and_sequences(tmp_path):
    broken, fixed = tmp_path / "broken.mcap", tmp_path / "fixed.mcap"
    _unfinished_log(broken, steps=20)
    recover(broken, fixed)
    before = [
        (c.topic, m.log_time, m.publish_time, m.sequence)
        for c, m in LogReader(broken).raw_messages()
    ]
    after_reader = LogReader(fixed)
    after = [
        (c.topic, m.log_time, m.publish_time, m.sequence) for c, m in after_reader.raw_messages()
    ]
    assert after == before
    assert after_reader.metadata[METADATA_NAME]["run"] == "{}"


def test_recover_refuses_an_empty_file(tmp_path):
    empty = tmp_path / "empty.mcap"
    empty.write_bytes(b"")
    with pytest.raises(EmptyLogError):
        recover(empty, tmp_path / "out.mcap")
    assert not (tmp_path / "out.mcap").exists()


def test_recover_command_reports_what_it_copied(tmp_path, capsys):
    broken, fixed = tmp_path / "broken.mcap", tmp_path / "fixed.mcap"
    _unfinished_log(broken, steps=5)
    assert cli(["recover", str(broken), "-o", str(fixed)]) == 0
    out, err = capsys.readouterr()
    assert "recovered" in out and "unfinished" in out
    assert "truncated" in err
