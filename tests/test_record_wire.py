"""The recorder stores what crossed the wire: same bytes, per-key channels, true times."""

from __future__ import annotations

import json
import struct
import time

import pytest
from test_record_support import client, publish, recorded, running_router, settle, wait_for

from schemas import codec
from schemas.keys import pose_msg
from tools.bench.record import synthetic_run
from tools.log.mcap_read import LogReader
from tools.log.recorder import (
    METADATA_NAME,
    STATS_METADATA_NAME,
    TF_TOPIC,
    Recorder,
    seq_attachment,
)


@pytest.fixture(scope="module")  # one router for the file: opening one takes ~0.5 s
def router():
    with running_router() as endpoint:
        yield endpoint


def _record(router: str, path, messages, *, until=None, **kwargs) -> tuple[list, dict]:
    """Record ``messages`` published through ``router``; wait until the recorder wrote
    those of ``until`` (default: all; one publisher's samples arrive in order)."""
    with client(router) as sub, client(router) as pub:
        with Recorder(path, session=sub, **kwargs) as rec:
            settle(pub)
            sent = publish(pub, messages)
            recorded(rec, sent if until is None else until)
        return sent, rec.stats()


def test_recorded_payloads_are_the_published_bytes_in_order(router, tmp_path):
    path = tmp_path / "run.mcap"
    sent, _ = _record(router, path, synthetic_run(robots=2, steps=20))
    wire = [(t, d) for t, _s, _l, _p, d in LogReader(path).messages() if t != TF_TOPIC]
    assert wire == sent


def test_each_key_gets_its_own_channel_with_the_ros2_type_of_its_topic(router, tmp_path):
    path = tmp_path / "run.mcap"
    _record(router, path, synthetic_run(robots=1, steps=3))
    reader = LogReader(path)
    list(reader.messages())
    types = {c.topic: (c.schema_name, c.message_encoding) for c in reader.channels.values()}
    assert types["zencbf/tb0/scan"] == ("sensor_msgs/msg/LaserScan", "cdr")
    assert types["zencbf/tb0/pose"] == ("geometry_msgs/msg/PoseStamped", "cdr")
    assert types["zencbf/world/map"] == ("zencbf_msgs/msg/StaticMap", "cdr")
    assert reader.header.profile == "ros2"


def test_log_time_is_receive_time_and_publish_time_is_the_header_stamp(router, tmp_path):
    path = tmp_path / "run.mcap"
    before = time.time_ns()
    _record(router, path, [("zencbf/tb0/pose", codec.encode(pose_msg(12.5, "world", 1, 2, 0)))])
    after = time.time_ns()
    (msg,) = [m for m in LogReader(path).messages() if m.topic == "zencbf/tb0/pose"]
    assert before <= msg.log_time <= after
    assert msg.publish_time == 12_500_000_000


def test_publisher_sequence_numbers_are_stored_as_mcap_sequence(router, tmp_path):
    path = tmp_path / "run.mcap"
    _record(router, path, [("zencbf/tb0/pose", codec.encode(pose_msg(0, "world", 0, 0, 0)))] * 5)
    reader = LogReader(path)
    seqs = [m.sequence for c, m in reader.raw_messages() if c.topic == "zencbf/tb0/pose"]
    assert seqs == [0, 1, 2, 3, 4]


def test_gaps_in_publisher_sequence_numbers_are_counted_per_key(router, tmp_path):
    payload = codec.encode(pose_msg(0, "world", 0, 0, 0))
    with client(router) as sub, client(router) as pub:
        with Recorder(tmp_path / "gaps.mcap", session=sub) as rec:
            settle(pub)
            publisher = pub.declare_publisher("zencbf/tb0/pose")
            for seq in [0, 1, 2, 5, 6, 9]:
                publisher.put(payload, attachment=seq_attachment(seq))
            recorded(rec, [("zencbf/tb0/pose", payload)] * 6)
            stats = rec.stats()["zencbf/tb0/pose"]
    assert (stats.received, stats.missing, stats.gaps) == (6, 4, 2)


def test_accounting_is_written_into_the_log_on_close(router, tmp_path):
    path = tmp_path / "run.mcap"
    _record(router, path, synthetic_run(robots=1, steps=4))
    topics = json.loads(LogReader(path).read_all_metadata()[STATS_METADATA_NAME]["topics"])
    assert topics["zencbf/tb0/scan"]["received"] == 4
    assert topics["zencbf/tb0/scan"]["missing"] == 0


def test_run_metadata_is_stored_with_the_prefix(router, tmp_path):
    path = tmp_path / "run.mcap"
    meta = {"scenario_toml": 'name = "x"\n', "run": json.dumps({"speed_limit": 0.2})}
    _record(router, path, synthetic_run(steps=1), metadata=meta)
    stored = LogReader(path).read_all_metadata()[METADATA_NAME]
    assert stored["scenario_toml"] == 'name = "x"\n'
    assert json.loads(stored["run"]) == {"speed_limit": 0.2}
    assert stored["prefix"] == "zencbf"


def test_every_pose_also_gives_a_world_to_robot_transform(router, tmp_path):
    path = tmp_path / "run.mcap"
    pose = pose_msg(3.0, "world", 1.5, -0.5, 0.3)
    _record(router, path, [("zencbf/tb1/pose", codec.encode(pose))])
    (tf,) = [m for m in LogReader(path).messages() if m.topic == TF_TOPIC]
    (transform,) = codec.decode(tf.schema_name, tf.data).transforms
    assert (transform.header.frame_id, transform.child_frame_id) == ("world", "tb1")
    assert (transform.transform.translation.x, transform.transform.translation.y) == (1.5, -0.5)
    assert transform.transform.rotation == pose.pose.orientation
    assert tf.publish_time == 3_000_000_000


def test_keys_under_another_prefix_are_not_recorded(router, tmp_path):
    path = tmp_path / "run.mcap"
    payload = codec.encode(pose_msg(0, "world", 0, 0, 0))
    sent = [("other/tb0/pose", payload), ("zencbf/tb0/pose", payload)]
    _record(router, path, sent, until=sent[1:])
    topics = {m.topic for m in LogReader(path).messages()}
    assert topics == {"zencbf/tb0/pose", TF_TOPIC}


def test_unknown_keys_under_the_prefix_are_counted_not_written(router, tmp_path):
    path = tmp_path / "run.mcap"
    pose = ("zencbf/tb0/pose", codec.encode(pose_msg(0, "world", 0, 0, 0)))
    _record(router, path, [("zencbf/tb0/banana", b"\x00\x01\x00\x00"), pose], until=[pose])
    meta = LogReader(path).read_all_metadata()[STATS_METADATA_NAME]
    assert json.loads(meta["unrecognised"]) == {"zencbf/tb0/banana": 1}
    assert {m.topic for m in LogReader(path).messages()} == {"zencbf/tb0/pose", TF_TOPIC}


def test_stamp_is_read_from_big_endian_cdr_too():
    from tools.log.recorder import cdr_stamp_ns

    payload = b"\x00\x00\x00\x00" + struct.pack(">iI", 7, 9) + b"\x00" * 8
    assert cdr_stamp_ns(payload) == 7_000_000_009


def test_a_failing_writer_is_reported_when_the_recorder_closes(router, tmp_path):
    with client(router) as sub, client(router) as pub:
        rec = Recorder(tmp_path / "run.mcap", session=sub)
        settle(pub)
        rec._writer._file.close()  # the disk goes away under the writer
        publish(pub, synthetic_run(steps=300))
        assert wait_for(lambda: rec._error is not None, timeout=30.0)  # its next flush failed
        with pytest.raises(RuntimeError, match="failed"):
            rec.close()
