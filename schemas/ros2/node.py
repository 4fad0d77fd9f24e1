"""One ROS 2 node on a Zenoh session, as rmw_zenoh shows it: tokens, keys, attachments.

:class:`Ros2Node` declares the node's NN token; its :meth:`~Ros2Node.publisher` and
:meth:`~Ros2Node.subscribe` declare the MP and MS tokens of each endpoint, so
``ros2 topic list`` and ``info`` on a ROS 2 machine connected to the same router see
them. A :class:`Ros2Publisher` puts CDR bytes on the topic's data key with the 33-byte
attachment, numbering its samples from 1.
"""

from __future__ import annotations

import itertools
import threading
import time
from collections.abc import Callable
from typing import Any

import zenoh

from schemas.bus import direct
from schemas.codec import encode
from schemas.ros2.attachment import _HEAD, GID_SIZE
from schemas.ros2.graph import (
    DEFAULT_QOS,
    PUBLISHER,
    SUBSCRIPTION,
    Qos,
    endpoint_token,
    gid_of,
    node_token,
)
from schemas.ros2.names import data_key

# Node and entity ids are counters of the session (rmw_zenoh: of the context).
_COUNTERS: dict[str, itertools.count] = {}
_COUNTERS_LOCK = threading.Lock()


def _next_id(zid: str) -> int:
    with _COUNTERS_LOCK:
        return next(_COUNTERS.setdefault(zid, itertools.count()))


class Ros2Publisher:
    """Publishes one ROS topic: CDR bytes on its data key, each with rmw_zenoh's attachment.

    ``seq`` counts the samples published so far; the attachment of the k-th carries k.
    Reliable, blocking congestion control (as :class:`schemas.bus.SeqPublisher`).
    """

    def __init__(
        self,
        session: zenoh.Session,
        key: str,
        token: str,
        *,
        block: bool = True,
        encoder: Callable[[Any], bytes] = encode,
    ) -> None:
        self.key = key
        self.token_key = token
        self.gid = gid_of(token)
        self._tail = bytes((GID_SIZE,)) + self.gid
        cc = zenoh.CongestionControl.BLOCK if block else zenoh.CongestionControl.DROP
        self._pub = session.declare_publisher(key, congestion_control=cc)
        self._token = session.liveliness().declare_token(token)
        self._encode = encoder
        self.seq = 0

    def put(self, msg: Any) -> None:
        """Encode ``msg`` (a :mod:`schemas.messages` dataclass) and publish it."""
        self.put_bytes(self._encode(msg))

    def put_bytes(self, data: bytes) -> None:
        """Publish CDR bytes with the next sequence number and the time now (ns)."""
        self.seq += 1
        self._pub.put(data, attachment=_HEAD.pack(self.seq, time.time_ns()) + self._tail)

    @property
    def matched(self) -> bool:
        """True when some subscriber matches this key (Zenoh's matching status)."""
        return bool(self._pub.matching_status.matching)

    def undeclare(self) -> None:
        self._token.undeclare()
        self._pub.undeclare()


class Ros2Node:
    """A ROS node ``namespace``/``name`` in ``domain`` on ``session``.

    It holds its NN token from the start, or with ``announce=False`` from :meth:`announce`
    on (an agent announces itself once its subscriptions exist: its token is what tells
    the world it is ready).
    """

    def __init__(
        self,
        session: zenoh.Session,
        name: str,
        namespace: str = "/",
        *,
        domain: int = 0,
        announce: bool = True,
    ) -> None:
        self.session = session
        self.name, self.namespace, self.domain = name, namespace, domain
        self.zid = str(session.info.zid())
        self.nid = _next_id(self.zid)
        self.token_key = node_token(domain, self.zid, self.nid, namespace, name)
        self._tokens: list[Any] = []
        self._announced = False
        if announce:
            self.announce()

    def announce(self) -> None:
        """Declare the node's NN token (once)."""
        if not self._announced:
            self._announced = True
            self._tokens.append(self.session.liveliness().declare_token(self.token_key))

    def endpoint_token(self, kind: str, topic: str, type_name: str, qos: Qos = DEFAULT_QOS) -> str:
        """The token key of a new endpoint of this node (a fresh entity id)."""
        eid = _next_id(self.zid)
        return endpoint_token(
            kind,
            self.domain,
            self.zid,
            self.nid,
            eid,
            self.namespace,
            self.name,
            topic,
            type_name,
            qos,
        )

    def publisher(
        self,
        topic: str,
        type_name: str,
        *,
        block: bool = True,
        encoder: Callable[[Any], bytes] = encode,
    ) -> Ros2Publisher:
        """A publisher of ``topic`` (``/tb0/cmd_vel``) carrying ``type_name``."""
        token = self.endpoint_token(PUBLISHER, topic, type_name)
        key = data_key(self.domain, topic, type_name)
        return Ros2Publisher(self.session, key, token, block=block, encoder=encoder)

    def announce_subscription(self, topic: str, type_name: str) -> None:
        """Hold the MS token of a subscription to ``topic`` (the data side is the caller's)."""
        token = self.endpoint_token(SUBSCRIPTION, topic, type_name)
        self._tokens.append(self.session.liveliness().declare_token(token))

    def subscribe(
        self, topic: str, type_name: str, callback: Callable[[zenoh.Sample], None]
    ) -> zenoh.Subscriber:
        """Subscribe to ``topic`` (its data key) and announce it with an MS token."""
        key = data_key(self.domain, topic, type_name)
        sub = self.session.declare_subscriber(key, direct(callback))
        self.announce_subscription(topic, type_name)
        return sub

    def close(self) -> None:
        """Undeclare the node's own and its subscriptions' tokens."""
        for t in self._tokens:
            t.undeclare()
        self._tokens.clear()
