"""A recorded log is a ROS 2 log: decoders that know nothing of schemas.codec read it all."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
from mcap.reader import make_reader
from mcap_ros2.decoder import DecoderFactory
from rosbags.highlevel import AnyReader
from test_record_support import client, publish, recorded, running_router, settle

from tools.bench.record import synthetic_run
from tools.log.recorder import Recorder


@pytest.fixture(scope="module")
def log(tmp_path_factory) -> tuple[Path, list[tuple[str, bytes]]]:
    """A synthetic two-robot run recorded through a real router; (path, what was sent)."""
    path = tmp_path_factory.mktemp("ros2") / "run.mcap"
    with running_router() as endpoint, client(endpoint) as sub, client(endpoint) as pub:
        with Recorder(path, session=sub) as rec:
            settle(pub)
            sent = publish(pub, synthetic_run(robots=2, steps=10))
            recorded(rec, sent)
    return path, sent


def test_mcap_ros2_decodes_every_message(log):
    path, sent = log
    decoded = {}
    with open(path, "rb") as f:
        reader = make_reader(f, decoder_factories=[DecoderFactory()])
        for _schema, channel, _message, ros_msg in reader.iter_decoded_messages():
            decoded.setdefault(channel.topic, []).append(ros_msg)
    assert sum(len(v) for k, v in decoded.items() if k != "/tf") == len(sent)
    scan = decoded["zencbf/tb1/scan"][3]
    assert scan.header.frame_id == "tb1" and len(scan.ranges) == 360
    assert decoded["zencbf/tb0/goal"][0].point.x == pytest.approx(1.2)
    assert [r.seq for r in decoded["zencbf/tb0/filter"]] == list(range(10))


def test_rosbags_decodes_every_message(log):
    path, sent = log
    counts: dict[str, int] = {}
    with AnyReader([path]) as reader:
        for connection, _t, raw in reader.messages():
            msg = reader.deserialize(raw, connection.msgtype)
            counts[connection.topic] = counts.get(connection.topic, 0) + 1
            if connection.topic == "zencbf/world/map":
                assert msg.robot_names == ["tb0", "tb1"]
                assert np.allclose(msg.robot_goals, [1.2, 0.0, 1.2, 0.2])
    assert sum(v for k, v in counts.items() if k != "/tf") == len(sent)


def test_transforms_decode_with_both_ros2_readers(log):
    path, _sent = log
    with AnyReader([path]) as reader:
        tf = [c for c in reader.connections if c.topic == "/tf"]
        frames = {
            reader.deserialize(raw, c.msgtype).transforms[0].child_frame_id
            for c, _t, raw in reader.messages(connections=tf)
        }
    assert frames == {"tb0", "tb1"}


def test_summary_is_written_when_the_recorder_closes(log):
    path, sent = log
    with open(path, "rb") as f:
        summary = make_reader(f).get_summary()
    assert summary is not None
    assert summary.statistics.message_count >= len(sent)
    assert summary.chunk_indexes
    assert max(c.uncompressed_size for c in summary.chunk_indexes) <= 64 * 1024
    assert {c.compression for c in summary.chunk_indexes} == {"zstd"}
