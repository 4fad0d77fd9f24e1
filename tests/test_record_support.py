"""Shared helpers of the record/replay/plot tests: a loopback Zenoh router, sessions, and
publishing a synthetic run through a real publisher (no tests in this module)."""

from __future__ import annotations

import socket
import struct
import time
from collections.abc import Iterable, Iterator
from contextlib import contextmanager

import zenoh

from tools.zenoh_conf import make_config

SEQ = struct.Struct("<Q")


def free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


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
    session: zenoh.Session, messages: Iterable[tuple[str, bytes]], *, period: float = 0.0
) -> list[tuple[str, bytes]]:
    """Publish (key, payload) pairs with per-key sequence attachments; return what was sent."""
    block = zenoh.CongestionControl.BLOCK
    publishers: dict[str, zenoh.Publisher] = {}
    counters: dict[str, int] = {}
    sent = []
    for key, payload in messages:
        if key not in publishers:
            publishers[key] = session.declare_publisher(key, congestion_control=block)
            counters[key] = 0
        publishers[key].put(payload, attachment=SEQ.pack(counters[key]))
        counters[key] += 1
        sent.append((key, payload))
        if period:
            time.sleep(period)
    return sent


def wait_for(predicate, timeout: float = 5.0) -> bool:
    deadline = time.monotonic() + timeout
    while time.monotonic() < deadline:
        if predicate():
            return True
        time.sleep(0.02)
    return predicate()


def settle() -> None:
    """Give a fresh subscription time to reach the router before publishing."""
    time.sleep(0.3)
