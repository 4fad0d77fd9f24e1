"""Shared helpers of the record/replay/plot tests: a loopback Zenoh router, sessions, and
publishing through a real publisher (no tests in this module)."""

from __future__ import annotations

import time
from collections import Counter
from collections.abc import Iterable, Iterator
from contextlib import contextmanager

import zenoh

from schemas.session import make_config
from tools.bench.record import free_port, publish_sequenced, until_matched


@contextmanager
def running_router() -> Iterator[str]:
    """A router session listening on a free loopback port; yields its endpoint."""
    endpoint = f"tcp/127.0.0.1:{free_port()}"
    with zenoh.open(make_config(mode="router", listen=[endpoint])):
        yield endpoint


@contextmanager
def client(endpoint: str) -> Iterator[zenoh.Session]:
    with zenoh.open(make_config(connect=[endpoint])) as session:
        yield session


def publish(
    session: zenoh.Session, messages: Iterable[tuple[str, bytes]]
) -> list[tuple[str, bytes]]:
    """Publish (key, payload) pairs with per-key sequence attachments; return what was sent."""
    sent = list(messages)
    publish_sequenced(session, sent)
    return sent


def wait_for(predicate, timeout: float = 5.0) -> bool:
    deadline = time.monotonic() + timeout
    while time.monotonic() < deadline:
        if predicate():
            return True
        time.sleep(0.02)
    return predicate()


def settle(session: zenoh.Session, key: str = "zencbf/settle", *, timeout: float = 30.0) -> None:
    """Wait until ``session`` knows of a subscription matching ``key`` (Zenoh's matching
    status): a fresh subscriber's declaration has reached the router and come back, so what
    ``session`` publishes next is routed to it. No fixed sleep: a loaded machine only waits
    longer."""
    pub = session.declare_publisher(key)
    try:
        if not until_matched(pub, timeout):
            raise AssertionError(f"no subscriber matching {key!r} after {timeout} s")
    finally:
        pub.undeclare()


def recorded(rec, sent: Iterable[tuple[str, bytes]], *, timeout: float = 30.0) -> None:
    """Wait until the recorder ``rec`` has written every (key, payload) of ``sent``: its
    per-key counts, as of a flush, reach what was sent on each key."""
    want = Counter(key for key, _payload in sent)

    def done() -> bool:
        rec.sync()
        have = rec.stats()
        return all(k in have and have[k].received >= n for k, n in want.items())

    if not wait_for(done, timeout):
        have = {k: s.received for k, s in rec.stats().items()}
        raise AssertionError(f"recorded {have}, sent {dict(want)} after {timeout} s")
