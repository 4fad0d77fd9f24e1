"""Reading logs that are empty, foreign, truncated or damaged: clear errors, and whatever
is readable is still read."""

from __future__ import annotations

import time
from pathlib import Path

import pytest
from mcap.writer import Writer

from tools.bench.record import synthetic_run
from tools.log.mcap_read import EmptyLogError, LogReader, McapLogError, NotMcapError
from tools.log.recorder import TF_TOPIC, LogWriter


def _write_log(path: Path, steps: int = 200) -> list[tuple[str, bytes]]:
    sent = list(synthetic_run(robots=2, steps=steps))
    with LogWriter(path, derive_tf=False) as writer:
        for key, payload in sent:
            writer.write(key, payload, log_time=time.time_ns())
    return sent


def test_an_empty_file_is_an_error_that_says_it_is_empty(tmp_path):
    path = tmp_path / "empty.mcap"
    path.write_bytes(b"")
    with pytest.raises(EmptyLogError, match="empty"):
        LogReader(path)


def test_a_missing_file_is_an_error_naming_it(tmp_path):
    with pytest.raises(McapLogError, match="no such file"):
        LogReader(tmp_path / "nope.mcap")


def test_a_file_that_is_not_mcap_is_an_error_saying_so(tmp_path):
    path = tmp_path / "notes.mcap"
    path.write_text("hello, this is text\n")
    with pytest.raises(NotMcapError, match="not an MCAP file"):
        LogReader(path)


def test_a_ros2_sqlite_bag_is_recognised_in_the_error(tmp_path):
    path = tmp_path / "bag.db3"
    path.write_bytes(b"SQLite format 3\x00" + bytes(100))
    with pytest.raises(NotMcapError, match="db3"):
        LogReader(path)


def test_a_complete_log_reads_without_problems(tmp_path):
    path = tmp_path / "ok.mcap"
    sent = _write_log(path)
    reader = LogReader(path)
    assert [(m.topic, m.data) for m in reader.messages()] == sent
    assert reader.complete and reader.problems == []


@pytest.mark.parametrize("fraction", [0.3, 0.5, 0.9])
def test_a_truncated_log_yields_a_prefix_of_its_messages_and_says_it_is_truncated(
    tmp_path, fraction
):
    path = tmp_path / "ok.mcap"
    sent = _write_log(path)
    cut = tmp_path / "cut.mcap"
    data = path.read_bytes()
    cut.write_bytes(data[: int(len(data) * fraction)])
    reader = LogReader(cut)
    got = [(m.topic, m.data) for m in reader.messages()]
    assert 0 < len(got) < len(sent)
    assert got == sent[: len(got)]
    assert not reader.complete
    assert any("truncated" in p or "without a footer" in p for p in reader.problems)


def test_a_corrupt_chunk_is_skipped_and_the_chunks_after_it_are_still_read(tmp_path):
    path = tmp_path / "ok.mcap"
    sent = _write_log(path, steps=300)
    data = bytearray(path.read_bytes())
    # the second chunk (the first one holds the schema and channel records)
    second_chunk = data.index(b"zstd", data.index(b"zstd") + 1) + 40
    data[second_chunk : second_chunk + 64] = bytes(64)
    bad = tmp_path / "bad.mcap"
    bad.write_bytes(bytes(data))
    reader = LogReader(bad)
    got = [(m.topic, m.data) for m in reader.messages()]
    assert 0 < len(got) < len(sent)
    assert got[-1] == sent[-1]
    assert any("chunk" in p for p in reader.problems)


def test_a_foreign_mcap_is_read_with_its_own_topics(tmp_path):
    path = tmp_path / "foreign.mcap"
    with open(path, "wb") as f:
        writer = Writer(f)
        writer.start(profile="", library="someone else")
        schema = writer.register_schema("thing", "jsonschema", b"{}")
        channel = writer.register_channel("/things", "json", schema)
        writer.add_message(channel, 5, b'{"a": 1}', 5)
        writer.finish()
    (msg,) = LogReader(path).messages()
    assert (msg.topic, msg.schema_name, msg.data) == ("/things", "thing", b'{"a": 1}')


def test_the_tf_channel_the_recorder_adds_is_marked_derived(tmp_path):
    path = tmp_path / "tf.mcap"
    with LogWriter(path) as writer:
        for key, payload in synthetic_run(steps=2):
            writer.write(key, payload, log_time=time.time_ns())
    reader = LogReader(path)
    list(reader.messages())
    (tf,) = [c for c in reader.channels.values() if c.topic == TF_TOPIC]
    assert tf.metadata == {"derived": "true"}
