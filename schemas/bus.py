"""Typed publishing and subscribing on Zenoh: CDR bytes plus a sequence number.

Every publisher attaches an 8-byte little-endian ``uint64`` sequence number per key
(starting at 0) so that recorders can count what was lost. Subscriptions hand their
samples to a single :class:`Inbox` (a thread-safe queue), so each process handles
its inputs in one thread, in arrival order, outside Zenoh's callback threads.

Every subscription of the wire is :func:`direct`: its callback runs in the Zenoh thread
that received the sample.
"""

from __future__ import annotations

import queue
import struct
from collections.abc import Callable
from dataclasses import dataclass
from typing import Any

import zenoh

from schemas.codec import encode

_SEQ = struct.Struct("<Q")


def direct(callback: Callable[[zenoh.Sample], Any]) -> zenoh.handlers.Callback:
    """``callback`` as a handler that runs in the Zenoh thread that received the sample.

    zenoh-python's default hands every sample to a Python thread of its own, one thread
    wake-up per sample; at 128 robots that is hundreds of context switches per tick in
    the world and two per step in each agent. A direct callback must be short and must
    not wait for other samples: take the bytes, pair or queue them, return.
    """
    return zenoh.handlers.Callback(callback, indirect=False)


class SeqPublisher:
    """A Zenoh publisher on one key that encodes messages and numbers them.

    Uses reliable, blocking congestion control: in lockstep a dropped command would
    stall the world for a whole timeout, so back-pressure is preferred to loss.
    """

    def __init__(
        self,
        session: zenoh.Session,
        key: str,
        *,
        block: bool = True,
        encoder: Callable[[Any], bytes] = encode,
    ) -> None:
        """``encoder``: message -> CDR bytes, for :meth:`put` (e.g. from :mod:`schemas.fastenc`)."""
        self.key = key
        cc = zenoh.CongestionControl.BLOCK if block else zenoh.CongestionControl.DROP
        self._pub = session.declare_publisher(key, congestion_control=cc)
        self._encode = encoder
        self.seq = 0

    def put(self, msg: Any) -> None:
        """Encode ``msg`` (a :mod:`schemas.messages` dataclass) and publish it."""
        self.put_bytes(self._encode(msg))

    def put_bytes(self, data: bytes) -> None:
        """Publish already-encoded CDR bytes with the next sequence number."""
        self._pub.put(data, attachment=_SEQ.pack(self.seq))
        self.seq += 1

    @property
    def matched(self) -> bool:
        """True when some subscriber matches this key (Zenoh's matching status)."""
        return bool(self._pub.matching_status.matching)

    def undeclare(self) -> None:
        self._pub.undeclare()


def seq_of(sample: zenoh.Sample) -> int | None:
    """The publisher's sequence number attached to ``sample``, or None."""
    att = sample.attachment
    if att is None:
        return None
    raw = att.to_bytes()
    return _SEQ.unpack(raw)[0] if len(raw) == 8 else None


@dataclass(frozen=True)
class Received:
    """One sample taken from the network: ``tag`` says which subscription it came from."""

    tag: str
    key: str
    payload: bytes
    seq: int | None


class Inbox:
    """One queue fed by several subscriptions; read with :meth:`get`."""

    def __init__(self) -> None:
        self._q: queue.SimpleQueue[Received] = queue.SimpleQueue()
        self._subs: list[zenoh.Subscriber] = []

    def subscribe(
        self,
        session: zenoh.Session,
        key_expr: str,
        tag: str,
        *,
        wake: Callable[[], None] | None = None,
    ) -> None:
        """Queue every sample on ``key_expr`` under ``tag``; call ``wake()`` after each."""

        def on_sample(sample: zenoh.Sample) -> None:
            self._q.put(
                Received(tag, str(sample.key_expr), sample.payload.to_bytes(), seq_of(sample))
            )
            if wake is not None:
                wake()

        self._subs.append(session.declare_subscriber(key_expr, direct(on_sample)))

    def put(self, item: Received) -> None:
        """Queue ``item`` as if it had arrived (e.g. a liveliness change)."""
        self._q.put(item)

    def get(self, timeout: float | None = None) -> Received | None:
        """The next sample, or None after ``timeout`` seconds without one."""
        try:
            return self._q.get(timeout=timeout)
        except queue.Empty:
            return None

    def get_nowait(self) -> Received | None:
        """The next sample if one is queued, else None."""
        try:
            return self._q.get_nowait()
        except queue.Empty:
            return None

    def empty(self) -> bool:
        """True when nothing is queued."""
        return self._q.empty()

    def close(self) -> None:
        """Undeclare every subscription (the session's ``with`` also does this)."""
        for s in self._subs:
            s.undeclare()
        self._subs.clear()
