"""`zencbf replay` republishes a log over Zenoh: same keys, same bytes, recorded spacing."""

from __future__ import annotations

import math
import threading
from pathlib import Path

import pytest
from test_record_support import client, running_router, settle, wait_for

from tools.bench.record import synthetic_run
from tools.log.recorder import TF_TOPIC, LogWriter, seq_from_attachment
from tools.log.replay import remap_key, replay

STEP_NS = 20_000_000


@pytest.fixture(scope="module")  # one router for the file: opening one takes ~0.5 s
def router():
    with running_router() as endpoint:
        yield endpoint


def _log(path: Path, *, prefix: str = "zencbf", steps: int = 5) -> list[tuple[str, bytes, int]]:
    """A log whose i-th message was received at i * 20 ms; returns (key, payload, log_time)."""
    rows = []
    with LogWriter(path, prefix=prefix) as writer:
        for i, (key, payload) in enumerate(synthetic_run(prefix=prefix, steps=steps)):
            t = 1_000_000_000 + i * STEP_NS
            writer.write(key, payload, log_time=t, seq=i)
            rows.append((key, payload, t))
    return rows


class _NoNetwork:
    """A stand-in session whose publishers send nowhere."""

    class _Publisher:
        def put(self, payload, *, attachment=None) -> None:
            pass

        def undeclare(self) -> None:
            pass

    def declare_publisher(self, key: str) -> _Publisher:
        return self._Publisher()


def _subscribe(session, key_expr: str) -> list[tuple[str, bytes, bytes | None]]:
    got: list[tuple[str, bytes, bytes | None]] = []
    lock = threading.Lock()

    def on_sample(sample) -> None:
        att = sample.attachment
        with lock:
            got.append((str(sample.key_expr), sample.payload.to_bytes(), att and att.to_bytes()))

    session.declare_subscriber(key_expr, on_sample)
    return got


def test_replay_republishes_every_recorded_key_in_order_with_the_same_bytes(router, tmp_path):
    path = tmp_path / "run.mcap"
    rows = _log(path)
    with client(router) as sub, client(router) as pub:
        got = _subscribe(sub, "zencbf/**")
        settle(pub)
        result = replay(str(path), pub, speed=math.inf)
        assert wait_for(lambda: len(got) >= len(rows))
    assert [(k, d) for k, d, _a in got] == [(k, d) for k, d, _t in rows]
    assert result.total == len(rows)


def test_replay_attaches_the_recorded_sequence_numbers(router, tmp_path):
    path = tmp_path / "run.mcap"
    rows = _log(path)
    with client(router) as sub, client(router) as pub:
        got = _subscribe(sub, "zencbf/**")
        settle(pub)
        replay(str(path), pub, speed=math.inf)
        assert wait_for(lambda: len(got) >= len(rows))
    assert [seq_from_attachment(a) for _k, _d, a in got] == list(range(len(rows)))


def test_replay_moves_keys_to_another_prefix(router, tmp_path):
    path = tmp_path / "run.mcap"
    rows = _log(path)
    with client(router) as sub, client(router) as pub:
        old = _subscribe(sub, "zencbf/**")
        new = _subscribe(sub, "lab/replay/**")
        settle(pub)
        settle(pub, "lab/replay/settle")
        replay(str(path), pub, speed=math.inf, prefix="lab/replay")
        assert wait_for(lambda: len(new) >= len(rows))
    assert [k for k, _d, _a in new] == ["lab/replay" + k[len("zencbf") :] for k, _d, _t in rows]
    assert old == []


def test_replay_leaves_out_the_derived_tf_channel(tmp_path):
    path = tmp_path / "run.mcap"
    _log(path)
    published: list[str] = []

    result = replay(
        str(path), _NoNetwork(), speed=math.inf, on_publish=lambda k, d: published.append(k)
    )
    assert TF_TOPIC in result.skipped_topics
    assert all(not k.startswith("/") for k in published)


def test_replay_waits_the_recorded_spacing_divided_by_the_speed(tmp_path):
    path = tmp_path / "run.mcap"
    rows = _log(path, steps=3)
    clock = [0.0]
    waits: list[float] = []

    def sleep(dt: float) -> None:
        waits.append(dt)
        clock[0] += dt

    replay(str(path), _NoNetwork(), speed=4.0, sleep=sleep, monotonic=lambda: clock[0])
    assert len(waits) == len(rows) - 1
    assert waits == pytest.approx([STEP_NS / 1e9 / 4.0] * (len(rows) - 1))


def test_remap_key_rejects_keys_outside_the_recorded_prefix():
    assert remap_key("zencbf/tb0/pose", "zencbf", "x") == "x/tb0/pose"
    assert remap_key("zencbfx/tb0/pose", "zencbf", "x") is None
    assert remap_key("/tf", "zencbf", None) is None


def test_replay_refuses_a_speed_that_is_not_positive(tmp_path):
    path = tmp_path / "run.mcap"
    _log(path, steps=1)
    with pytest.raises(ValueError, match="speed"):
        replay(str(path), object(), speed=0.0)


def test_replay_command_publishes_the_log_to_the_given_router(router, tmp_path, capsys):
    from tools.cli import main as cli

    path = tmp_path / "run.mcap"
    rows = _log(path)
    with client(router) as sub:
        got = _subscribe(sub, "zencbf/**")
        with client(router) as probe:
            settle(probe)  # the router knows the subscription, so the replay's session will
        assert cli(["replay", str(path), "--connect", router, "--speed", "100"]) == 0
        assert wait_for(lambda: len(got) >= len(rows))
    assert f"done: {len(rows)} samples" in capsys.readouterr().out
