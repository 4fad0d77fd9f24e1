"""Shared helpers of the record/replay/plot tests: a loopback Zenoh router, sessions, and
publishing through a real publisher (no tests in this module)."""

from __future__ import annotations

import time
from collections.abc import Iterable, Iterator
from contextlib import contextmanager

import zenoh

from schemas.session import make_config
from tools.bench.record import free_port, publish_sequenced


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


def settle() -> None:
    """Give a fresh subscription time to reach the router before publishing."""
    time.sleep(0.3)
