"""The two wires a run can speak, behind one interface: which key a (robot, topic) travels
on, what each sample carries beside its CDR bytes, and how a process announces itself.

* ``bridge``: the layout of :mod:`schemas.keys` (``<prefix>/<robot>/<topic>``, the shape
  zenoh-bridge-ros2dds uses), an 8-byte sequence number from 0 on every sample, and the
  agent's liveliness token ``<prefix>/<robot>/agent``.
* ``ros2``: what rmw_zenoh_cpp speaks (:mod:`schemas.ros2`): ROS topics
  ``/<namespace>/<robot>/scan|pose|goal|cmd_vel|filter``, ``/<namespace>/clock`` and
  ``/<namespace>/tf``, the world's ``/<namespace>/zencbf/events|map``; data keys
  ``<domain>/<topic>/<pkg>::msg::dds_::<Type>_/RIHS01_<hex>``; the 33-byte attachment
  (sequence from 1); one ROS node per process (``/<namespace>/<robot>/zencbf_agent``,
  ``/<namespace>/zencbf_world``, ...) with its NN, MP and MS graph tokens. An agent is live
  while its node's NN token exists.

Processes get a wire from :func:`wire_from_args` and open it on their session
(:meth:`Wire.open`); keys, publishers and subscriptions then come from the wire, so the
agent, the world and the tools do not know which one they speak.
"""

from __future__ import annotations

import argparse
from collections.abc import Callable, Iterable
from typing import Any, Protocol

import zenoh

from schemas import keys
from schemas.bus import SeqPublisher, direct
from schemas.codec import encode
from schemas.ros2 import graph, names
from schemas.ros2.attachment import attachment_seq
from schemas.ros2.node import Ros2Node

WIRES = ("bridge", "ros2")
DEFAULT_WIRE = "ros2"
#: the ROS node name of each kind of zencbf process (agents' live in their robot's namespace)
AGENT_NODE = "zencbf_agent"
#: the chunk under which the world's own topics (events, map) go on the ros2 wire
ZENCBF_NS = "zencbf"


class Publisher(Protocol):
    key: str
    seq: int

    def put(self, msg: Any) -> None: ...
    def put_bytes(self, data: bytes) -> None: ...
    @property
    def matched(self) -> bool: ...
    def undeclare(self) -> None: ...


class Endpoints(Protocol):
    """A process's presence on a wire: its publishers, subscriptions and tokens."""

    def publisher(
        self, owner: str, topic: str, *, block: bool = True, encoder: Callable[[Any], bytes] = ...
    ) -> Publisher: ...
    def subscribe(
        self, owner: str, topic: str, callback: Callable[[zenoh.Sample], None]
    ) -> zenoh.Subscriber: ...
    def subscribe_all(
        self, topic: str, robots: Iterable[str], callback: Callable[[zenoh.Sample], None]
    ) -> zenoh.Subscriber: ...
    def announce_all(self, topic: str, robots: Iterable[str]) -> None: ...
    def hold_agent_token(self, robot: str) -> None: ...
    def close(self) -> None: ...


class Wire(Protocol):
    name: str

    def robot_key(self, robot: str, topic: str) -> str: ...
    def world_key(self, topic: str) -> str: ...
    def all_robots_key(self, topic: str) -> str: ...
    def everything_key(self) -> str: ...
    def parse_key(self, key: str) -> tuple[str, str]: ...
    def channel_name(self, key: str) -> str: ...
    def key_of_channel(self, name: str, type_name: str) -> str: ...
    def seq_of(self, attachment: bytes | None) -> int | None: ...
    @property
    def first_seq(self) -> int: ...
    @property
    def agents_token_expr(self) -> str: ...
    def agent_of_token(self, key: str) -> str | None: ...
    def recorder_token_key(self) -> str: ...
    def open(self, session: zenoh.Session, node: str, *, robot: str | None = None) -> Endpoints: ...


# ---- bridge ------------------------------------------------------------------------------


class BridgeWire:
    """``<prefix>/<robot>/<topic>`` keys with 8-byte sequence numbers (see :mod:`schemas.keys`)."""

    name = "bridge"
    first_seq = 0

    def __init__(self, prefix: str = keys.DEFAULT_PREFIX) -> None:
        self.prefix = keys.validate_prefix(prefix)

    def robot_key(self, robot: str, topic: str) -> str:
        return keys.robot_key(self.prefix, robot, topic)

    def world_key(self, topic: str) -> str:
        return keys.world_key(self.prefix, topic)

    def all_robots_key(self, topic: str) -> str:
        return keys.all_robots_key(self.prefix, topic)

    def everything_key(self) -> str:
        return keys.everything_key(self.prefix)

    def parse_key(self, key: str) -> tuple[str, str]:
        return keys.parse_key(self.prefix, key)

    def channel_name(self, key: str) -> str:
        """The name a recording gives the key's channel: the key itself."""
        return key

    def key_of_channel(self, name: str, type_name: str) -> str:
        return name

    def seq_of(self, attachment: bytes | None) -> int | None:
        if attachment is None or len(attachment) != 8:
            return None
        return int.from_bytes(attachment, "little")

    @property
    def agents_token_expr(self) -> str:
        return keys.agent_token_key(self.prefix, "*")

    def recorder_token_key(self) -> str:
        """The liveliness key a recorder holds once it records (:func:`keys.recorder_token_key`)."""
        return keys.recorder_token_key(self.prefix)

    def agent_of_token(self, key: str) -> str | None:
        parts = key.split("/")
        if len(parts) < 2 or parts[-1] != keys.AGENT_TOKEN:
            return None
        return parts[-2]

    def open(self, session: zenoh.Session, node: str, *, robot: str | None = None) -> _BridgeEnd:
        return _BridgeEnd(self, session)


class _BridgeEnd:
    def __init__(self, wire: BridgeWire, session: zenoh.Session) -> None:
        self.wire, self.session = wire, session
        self._tokens: list[Any] = []

    def _key(self, owner: str, topic: str) -> str:
        return (
            self.wire.world_key(topic) if owner == keys.WORLD else self.wire.robot_key(owner, topic)
        )

    def publisher(
        self,
        owner: str,
        topic: str,
        *,
        block: bool = True,
        encoder: Callable[[Any], bytes] = encode,
    ) -> SeqPublisher:
        return SeqPublisher(self.session, self._key(owner, topic), block=block, encoder=encoder)

    def subscribe(self, owner: str, topic: str, callback: Callable[[zenoh.Sample], None]):
        return self.session.declare_subscriber(self._key(owner, topic), direct(callback))

    def subscribe_all(self, topic: str, robots: Iterable[str], callback):
        key = self.wire.all_robots_key(topic)
        return self.session.declare_subscriber(key, direct(callback))

    def announce_all(self, topic: str, robots: Iterable[str]) -> None:
        """Nothing to announce: the bridge layout has no graph."""

    def hold_agent_token(self, robot: str) -> None:
        key = keys.agent_token_key(self.wire.prefix, robot)
        self._tokens.append(self.session.liveliness().declare_token(key))

    def close(self) -> None:
        for t in self._tokens:
            t.undeclare()
        self._tokens.clear()


# ---- ros2 --------------------------------------------------------------------------------


class Ros2Wire:
    """rmw_zenoh's keys, attachments and graph tokens (see :mod:`schemas.ros2`).

    ``namespace``: an optional ROS namespace (``"lab"`` or ``"/lab"``) in front of every
    topic; ``domain``: the ROS domain id (default ``$ROS_DOMAIN_ID``, else 0).
    ``interfaces``: robot -> :class:`schemas.ros2.interfaces.RobotInterface`, the topic
    names and message types of robots that speak other than zencbf (see that module);
    their samples are converted on the way in and out, so agents do not see the difference.
    """

    name = "ros2"
    first_seq = 1

    def __init__(
        self,
        namespace: str = "",
        domain: int | str | None = None,
        *,
        interfaces: dict[str, Any] | None = None,
    ) -> None:
        self.domain = names.domain_id(domain)
        self.namespace = names.join_name(namespace) if namespace.strip("/") else "/"
        self._ns = "" if self.namespace == "/" else self.namespace
        self.interfaces = dict(interfaces or {})
        self._by_topic: dict[str, tuple[str, str]] = {}
        for topic in keys.WORLD_TOPICS:
            self._by_topic[self.topic_name(keys.WORLD, topic)] = (keys.WORLD, topic)
        for robot, iface in self.interfaces.items():
            for topic, ep in iface.endpoints.items():
                self._by_topic[ep.topic] = (robot, topic)

    def _endpoint(self, robot: str, topic: str) -> Any:
        iface = self.interfaces.get(robot)
        return None if iface is None else iface.endpoints.get(topic)

    def type_of(self, owner: str, topic: str) -> str:
        """The message type ``owner``'s ``topic`` travels as (its interface's, or zencbf's)."""
        ep = self._endpoint(owner, topic)
        return ep.type_name if ep is not None else keys.message_type_for_topic(topic)

    # names

    def topic_name(self, owner: str, topic: str) -> str:
        """The ROS topic of (robot or ``"world"``, topic), e.g. ``/tb0/scan``, ``/clock``."""
        if owner == keys.WORLD:
            if topic not in keys.WORLD_TOPICS:
                raise ValueError(
                    f"{topic!r} is not a world topic; world topics: {', '.join(keys.WORLD_TOPICS)}"
                )
            if topic in ("clock", "tf"):
                return names.join_name(self._ns, topic)
            return names.join_name(self._ns, ZENCBF_NS, topic)
        keys.validate_robot_name(owner)
        ep = self._endpoint(owner, topic)
        if ep is not None:
            return ep.topic
        if topic not in keys.ROBOT_TOPICS:
            raise ValueError(
                f"{topic!r} is not a robot topic; robot topics: {', '.join(keys.ROBOT_TOPICS)}"
            )
        return names.join_name(self._ns, owner, topic)

    def robot_namespace(self, robot: str) -> str:
        """The ROS namespace of a robot's own node: ``/<namespace>/<robot>``."""
        return names.join_name(self._ns, keys.validate_robot_name(robot))

    # keys

    def robot_key(self, robot: str, topic: str) -> str:
        keys.validate_robot_name(robot)
        return names.data_key(
            self.domain, self.topic_name(robot, topic), self.type_of(robot, topic)
        )

    def world_key(self, topic: str) -> str:
        return names.data_key(
            self.domain, self.topic_name(keys.WORLD, topic), keys.message_type_for_topic(topic)
        )

    def all_robots_key(self, topic: str) -> str:
        """Every robot's ``topic``: ``<domain>/<ns>/*/<topic>/<type>/<hash>``."""
        example = self.robot_key("x", topic).split("/")
        i = len(self._ns.strip("/").split("/")) + 1 if self._ns else 1
        example[i] = "*"
        return "/".join(example)

    def everything_key(self) -> str:
        return f"{self.domain}/**" if not self._ns else f"{self.domain}/{self._ns.strip('/')}/**"

    def parse_key(self, key: str) -> tuple[str, str]:
        """A data key -> (robot or ``"world"``, topic); ``ValueError`` for any other key,
        including one with a type or hash other than the topic's."""
        dom, topic_name, type_name, hash_ = names.parse_data_key(key)
        if dom != self.domain:
            raise ValueError(f"key {key!r} is in ROS domain {dom}, not {self.domain}")
        found = self.parse_topic(topic_name)
        want = self.type_of(*found)
        if (type_name, hash_) != (want, _hash(want)):
            raise ValueError(
                f"key {key!r} carries {type_name} {hash_}; {topic_name} is {want} {_hash(want)}"
            )
        return found

    def parse_topic(self, name: str) -> tuple[str, str]:
        """A ROS topic of this run (``/tb0/scan``) -> (robot or ``"world"``, topic)."""
        found = self._by_topic.get(name)
        if found is None:
            head = self._ns + "/"
            rest = name[len(head) :].split("/") if name.startswith(head) else []
            if len(rest) != 2 or rest[1] not in keys.ROBOT_TOPICS:
                raise ValueError(f"{name!r} is not a ROS topic of this run")
            keys.validate_robot_name(rest[0])
            found = (rest[0], rest[1])
        return found

    def channel_name(self, key: str) -> str:
        """The name a recording gives the key's channel: its ROS topic (``/tb0/scan``)."""
        return names.parse_data_key(key)[1]

    def key_of_channel(self, name: str, type_name: str) -> str:
        return names.data_key(self.domain, name, type_name)

    def seq_of(self, attachment: bytes | None) -> int | None:
        return attachment_seq(attachment)

    # agents' liveliness: the NN token of their node

    @property
    def agents_token_expr(self) -> str:
        return f"{graph.ADMIN_SPACE}/{self.domain}/*/*/*/{graph.NODE}/*/*/{AGENT_NODE}"

    def recorder_token_key(self) -> str:
        """The liveliness key a recorder holds once it records: ``<domain>[/<ns>]/@recorder``
        (a verbatim chunk, so no data key expression matches it)."""
        ns = self._ns.strip("/")
        return f"{self.domain}/{ns + '/' if ns else ''}@recorder"

    def agent_of_token(self, key: str) -> str | None:
        try:
            ent = graph.parse_token(key)
        except ValueError:
            return None
        if ent.kind != graph.NODE or ent.node != AGENT_NODE or ent.domain != self.domain:
            return None
        head, _, robot = ent.namespace.rpartition("/")
        if (head or "/") != (self._ns or "/") or not keys.is_valid_robot_name(robot):
            return None
        return robot

    def node_tokens_expr(self, node: str, *, robot: str | None = None) -> str:
        """Every graph token (NN, MP, MS) of a zencbf node, whatever its session: for ACLs."""
        ns = self.robot_namespace(robot) if robot else (self._ns or "/")
        return f"{graph.ADMIN_SPACE}/{self.domain}/*/*/*/*/%/{graph.mangle(ns)}/{node}/**"

    def open(self, session: zenoh.Session, node: str, *, robot: str | None = None) -> _Ros2End:
        """``node`` in the run's namespace, or in ``robot``'s (``/<ns>/<robot>``)."""
        ns = self.robot_namespace(robot) if robot else (self._ns or "/")
        # An agent's node token is its liveliness: announced by hold_agent_token, last.
        announce = node != AGENT_NODE
        return _Ros2End(self, Ros2Node(session, node, ns, domain=self.domain, announce=announce))


def _converter_in(topic: str, type_name: str) -> Callable[[bytes], bytes]:
    from schemas.ros2 import interfaces

    if topic == "pose":
        return lambda b: interfaces.pose_to_own(type_name, b)
    raise ValueError(f"cannot receive {topic} as {type_name}: no converter")


def _converter_out(topic: str, type_name: str) -> Callable[[bytes], bytes]:
    from schemas.ros2 import interfaces

    if topic == "cmd_vel":
        return lambda b: interfaces.cmd_from_own(type_name, b)
    if topic == "pose":
        return lambda b: interfaces.pose_from_own(type_name, b)
    raise ValueError(f"cannot send {topic} as {type_name}: no converter")


class _Payload:
    __slots__ = ("_data",)

    def __init__(self, data: bytes) -> None:
        self._data = data

    def to_bytes(self) -> bytes:
        return self._data


class _ConvertedSample:
    """What a converting subscription hands on: the sample with its payload converted."""

    __slots__ = ("key_expr", "attachment", "kind", "payload")

    def __init__(self, sample: zenoh.Sample, data: bytes) -> None:
        self.key_expr, self.attachment, self.kind = sample.key_expr, sample.attachment, sample.kind
        self.payload = _Payload(data)


def _converting_callback(
    convert: Callable[[bytes], bytes], callback: Callable[[Any], None]
) -> Callable[[zenoh.Sample], None]:
    def on_sample(sample: zenoh.Sample) -> None:
        try:
            data = convert(sample.payload.to_bytes())
        except ValueError:  # DecodeError included: handed on as received, refused there
            data = sample.payload.to_bytes()
        callback(_ConvertedSample(sample, data))

    return on_sample


class _Converting:
    """A publisher that converts zencbf's own bytes to the robot's type before sending."""

    def __init__(self, pub: Any, convert: Callable[[bytes], bytes], encoder) -> None:
        self._pub, self._convert, self._encode = pub, convert, encoder
        self.key = pub.key

    @property
    def seq(self) -> int:
        return self._pub.seq

    def put(self, msg: Any) -> None:
        self._pub.put_bytes(self._convert(self._encode(msg)))

    def put_bytes(self, data: bytes) -> None:
        self._pub.put_bytes(self._convert(data))

    @property
    def matched(self) -> bool:
        return self._pub.matched

    def undeclare(self) -> None:
        self._pub.undeclare()


def _hash(type_name: str) -> str:
    from schemas.ros2.typehash import type_hash

    return type_hash(type_name)


class _Ros2End:
    def __init__(self, wire: Ros2Wire, node: Ros2Node) -> None:
        self.wire, self.node = wire, node

    def publisher(
        self,
        owner: str,
        topic: str,
        *,
        block: bool = True,
        encoder: Callable[[Any], bytes] = encode,
    ):
        name, type_name = self.wire.topic_name(owner, topic), self.wire.type_of(owner, topic)
        pub = self.node.publisher(name, type_name, block=block, encoder=encoder)
        if type_name == keys.message_type_for_topic(topic):
            return pub
        return _Converting(pub, _converter_out(topic, type_name), encoder)

    def subscribe(self, owner: str, topic: str, callback: Callable[[zenoh.Sample], None]):
        name, type_name = self.wire.topic_name(owner, topic), self.wire.type_of(owner, topic)
        if type_name != keys.message_type_for_topic(topic):
            callback = _converting_callback(_converter_in(topic, type_name), callback)
        return self.node.subscribe(name, type_name, callback)

    def subscribe_all(self, topic: str, robots: Iterable[str], callback):
        """One Zenoh subscription for every robot's ``topic``, one MS token per robot (a
        robot with its own interface for ``topic`` gets a subscription of its own)."""
        robots = list(robots)
        own = [r for r in robots if self.wire._endpoint(r, topic) is not None]
        subs = [self.subscribe(r, topic, callback) for r in own]
        key = self.wire.all_robots_key(topic)
        sub = self.node.session.declare_subscriber(key, direct(callback))
        self.announce_all(topic, [r for r in robots if r not in own])
        return [sub, *subs] if subs else sub

    def announce_all(self, topic: str, robots: Iterable[str]) -> None:
        """MS tokens for every robot's ``topic`` (its data side subscribed by the caller)."""
        for r in robots:
            name, type_name = self.wire.topic_name(r, topic), self.wire.type_of(r, topic)
            self.node.announce_subscription(name, type_name)

    def hold_agent_token(self, robot: str) -> None:
        """Announce the agent's node: its NN token is the agent's liveliness."""
        self.node.announce()

    def close(self) -> None:
        self.node.close()


# ---- choosing one ------------------------------------------------------------------------


def make_wire(
    name: str = DEFAULT_WIRE,
    *,
    prefix: str = keys.DEFAULT_PREFIX,
    namespace: str = "",
    domain: int | str | None = None,
    interfaces: dict[str, Any] | None = None,
) -> BridgeWire | Ros2Wire:
    """The wire called ``name`` (``"bridge"`` or ``"ros2"``; ``interfaces``: ros2 only)."""
    if name == "bridge":
        return BridgeWire(prefix)
    if name == "ros2":
        return Ros2Wire(namespace, domain, interfaces=interfaces)
    raise ValueError(f"unknown wire {name!r}; use one of {', '.join(WIRES)}")


def add_wire_arguments(parser: argparse.ArgumentParser | Any) -> None:
    """``--wire``, ``--namespace`` and ``--interfaces`` (the ros2 wire's domain comes from
    $ROS_DOMAIN_ID)."""
    parser.add_argument(
        "--wire",
        choices=WIRES,
        default=DEFAULT_WIRE,
        help=f"bridge: <prefix>/<robot>/<topic> keys; ros2: rmw_zenoh (default {DEFAULT_WIRE})",
    )
    parser.add_argument(
        "--namespace",
        default="",
        help="ROS namespace in front of every topic on the ros2 wire (default none)",
    )
    parser.add_argument(
        "--interfaces",
        metavar="FILE.toml",
        help="per robot: the ROS topics and types of its scan, pose and cmd_vel (ros2 wire;"
        " see schemas/ros2/interfaces.py and ros2/interfaces/tb3_paper.toml)",
    )


def wire_from_args(args: argparse.Namespace) -> BridgeWire | Ros2Wire:
    """The wire a parsed command line asks for (``--wire``, ``--prefix``, ``--namespace``)."""
    name = getattr(args, "wire", DEFAULT_WIRE)
    path = getattr(args, "interfaces", None)
    if path and name != "ros2":
        raise ValueError("--interfaces needs --wire ros2 (robot interfaces are ROS topics)")
    interfaces = None
    if path:
        from schemas.ros2.interfaces import load_interfaces

        interfaces = load_interfaces(path)
    return make_wire(
        name,
        prefix=getattr(args, "prefix", keys.DEFAULT_PREFIX),
        namespace=getattr(args, "namespace", "") or "",
        interfaces=interfaces,
    )


__all__ = [
    "BridgeWire",
    "Ros2Wire",
    "make_wire",
    "add_wire_arguments",
    "wire_from_args",
]
