"""rmw_zenoh's graph: the ``@ros2_lv`` liveliness tokens, QoS strings and entity GIDs.

Every ROS node holds a token (entity ``NN``), and every publisher (``MP``) and
subscription (``MS``) one more; ``ros2 node list``, ``topic list``, ``info`` read them::

    @ros2_lv/<domain>/<zid>/<nid>/<id>/<NN|MP|MS>/<enclave>/<namespace>/<node>
            [/<topic>/<dds type>/<type hash>/<qos>]

``zid`` is the Zenoh session id (hex), ``nid`` the node's id and ``id`` the entity's (the
node's own for NN), decimal counters of the session; names are "mangled" (``/`` -> ``%``),
so ``/`` is ``%`` and ``/tb0/scan`` is ``%tb0%scan``. The QoS string writes each value
that differs from rmw_zenoh's default (reliable, volatile, keep_last 42, infinite
deadline, lifespan and lease, automatic liveliness) and leaves the others empty:
``<rel>:<dur>:<hist>,<depth>:<deadline s>,<ns>:<lifespan s>,<ns>:<liv>,<lease s>,<ns>``,
so the default is ``::,:,:,:,,``. An entity's GID is XXH3-128 of its token key
(low 64 bits then high 64 bits, little-endian), as rmw_zenoh computes it.
"""

from __future__ import annotations

from dataclasses import dataclass

import xxhash

from schemas.ros2.names import dds_type_name, ros_type_name, validate_topic_name
from schemas.ros2.typehash import type_hash

ADMIN_SPACE = "@ros2_lv"
NODE, PUBLISHER, SUBSCRIPTION = "NN", "MP", "MS"
#: rmw_qos_*_policy_e values
RELIABLE, BEST_EFFORT = 1, 2
TRANSIENT_LOCAL, VOLATILE = 1, 2
KEEP_LAST, KEEP_ALL = 1, 2


@dataclass(frozen=True)
class Qos:
    """The QoS a token announces (the parts rmw_zenoh uses; the rest stay at its defaults)."""

    reliability: int = RELIABLE
    durability: int = VOLATILE
    history: int = KEEP_LAST
    depth: int = 42

    def keyexpr(self) -> str:
        """This QoS as the last chunk of a token, e.g. ``"2::,5:,:,:,,"`` for best effort, 5."""
        rel = "" if self.reliability == RELIABLE else str(self.reliability)
        dur = "" if self.durability == VOLATILE else str(self.durability)
        hist = "" if self.history == KEEP_LAST else str(self.history)
        depth = "" if self.depth == 42 else str(self.depth)
        return f"{rel}:{dur}:{hist},{depth}:,:,:,,"


DEFAULT_QOS = Qos()


def mangle(name: str) -> str:
    """A ROS name as one key chunk: every ``/`` becomes ``%``."""
    return name.replace("/", "%")


def demangle(chunk: str) -> str:
    """The inverse of :func:`mangle`."""
    return chunk.replace("%", "/")


def node_token(
    domain: int, zid: str, nid: int, namespace: str, name: str, *, enclave: str = "/"
) -> str:
    """The NN token of node ``name`` in ``namespace`` (``"/"`` or ``"/tb0"``)."""
    ns = "/" if namespace == "/" else validate_topic_name(namespace)
    return f"{ADMIN_SPACE}/{domain}/{zid}/{nid}/{nid}/{NODE}/{mangle(enclave)}/{mangle(ns)}/{name}"


def endpoint_token(
    kind: str,
    domain: int,
    zid: str,
    nid: int,
    eid: int,
    namespace: str,
    node: str,
    topic: str,
    type_name: str,
    qos: Qos = DEFAULT_QOS,
    *,
    enclave: str = "/",
) -> str:
    """The MP or MS token of a publisher or subscription of ``node`` on ``topic``."""
    if kind not in (PUBLISHER, SUBSCRIPTION):
        raise ValueError(f"entity kind {kind!r}: use 'MP' (publisher) or 'MS' (subscription)")
    ns = "/" if namespace == "/" else validate_topic_name(namespace)
    return (
        f"{ADMIN_SPACE}/{domain}/{zid}/{nid}/{eid}/{kind}/{mangle(enclave)}/{mangle(ns)}/{node}"
        f"/{mangle(validate_topic_name(topic))}/{dds_type_name(type_name)}"
        f"/{type_hash(type_name)}/{qos.keyexpr()}"
    )


@dataclass(frozen=True)
class Entity:
    """A parsed token. ``topic``, ``type_name`` and ``type_hash`` are empty for a node."""

    domain: int
    zid: str
    nid: int
    id: int
    kind: str
    enclave: str
    namespace: str
    node: str
    topic: str = ""
    type_name: str = ""
    type_hash: str = ""
    qos: str = ""


def parse_token(key: str) -> Entity:
    """Parse an ``@ros2_lv`` token key; ``ValueError`` saying what is wrong otherwise."""
    p = key.split("/")
    if len(p) < 9 or p[0] != ADMIN_SPACE or any(not c for c in p):
        raise ValueError(f"{key!r} is not an {ADMIN_SPACE} token with at least 9 chunks")
    kind = p[5]
    if kind not in (NODE, PUBLISHER, SUBSCRIPTION, "SS", "SC"):
        raise ValueError(f"{key!r}: unknown entity kind {kind!r}")
    head = (int(p[1]), p[2], int(p[3]), int(p[4]), kind, demangle(p[6]), demangle(p[7]), p[8])
    if kind == NODE:
        if len(p) != 9:
            raise ValueError(f"{key!r}: a node token has 9 chunks, this one {len(p)}")
        return Entity(*head)
    if len(p) != 13:
        raise ValueError(f"{key!r}: an endpoint token has 13 chunks, this one {len(p)}")
    return Entity(*head, demangle(p[9]), ros_type_name(p[10]), p[11], p[12])


def gid_of(token: str) -> bytes:
    """The 16-byte GID rmw_zenoh gives the entity holding ``token``."""
    return xxhash.xxh3_128_intdigest(token.encode()).to_bytes(16, "little")
