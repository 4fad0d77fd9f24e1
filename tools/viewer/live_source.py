"""A live run on Zenoh, as a :class:`tools.viewer.model.RunState` that keeps up.

The subscriber callback (Zenoh's thread) only files the raw payload: for the frequent
keys (pose, scan, filter, clock) it overwrites the latest payload of that key; the rare
ones (events, goals, map) are queued, every one. A background thread wakes ``rate_hz``
times a second, decodes what was filed and ingests it. So the viewer decodes at most
``rate_hz`` samples per robot and topic, whatever the run's rate, and never slows the
publishers down (nothing blocks in the callback; the subscription is best effort for
the viewer only).
"""

from __future__ import annotations

import sys
import threading
import time
from typing import Any

from schemas import keys, validate
from schemas.bus import SeqPublisher
from schemas.codec import decode
from tools.viewer.model import RunState

#: topics of which only the latest sample matters
LATEST_ONLY: frozenset[str] = frozenset({"pose", "scan", "filter", "clock"})
#: topics of which every sample matters
EVERY: frozenset[str] = frozenset({"events", "goal", "map"})
#: |u| or |u_nom| (m/s) of a filter record beyond this is absurd
FILTER_SPEED_MAX = 10.0


def absurd_reason(robot: str, topic: str, msg: Any) -> str | None:
    """Why a decoded robot pose, scan, goal or filter record makes no sense, or None."""
    if topic == "pose":
        p, q = msg.pose.position, msg.pose.orientation
        return validate.pose(msg.header.frame_id, p.x, p.y, p.z, (q.x, q.y, q.z, q.w))
    if topic == "scan":
        r = msg.ranges
        return validate.scan(msg.header.frame_id, robot, r, r.size, msg.scan_time)
    if topic == "goal":
        return validate.goal(msg.header.frame_id, msg.point.x, msg.point.y)
    if topic == "filter":
        u_nom, u = tuple(msg.u_nom), tuple(msg.u)
        return validate.filter_record(
            msg.header.frame_id,
            robot,
            msg.k_sts,
            u_nom,
            u,
            speed_max=FILTER_SPEED_MAX,
            sense=msg.sense,
        )
    return None


class LiveSource:
    """Subscribes to the shown keys under ``prefix`` on ``session`` and keeps :attr:`state`
    current.

    Use as a context manager, or call :meth:`start` and :meth:`close`.
    """

    def __init__(
        self, session: Any, prefix: str, *, rate_hz: float = 20.0, wire: Any = None
    ) -> None:
        """``wire``: a :mod:`schemas.wire` wire to watch (default the bridge layout of
        ``prefix``)."""
        from schemas.wire import BridgeWire

        self.session = session
        self.prefix = keys.validate_prefix(prefix)
        self.wire = wire or BridgeWire(prefix)
        self._end: Any = None
        self.rate_hz = rate_hz
        self.state = RunState(keep_heavy=2)
        self._latest: dict[str, tuple[str, str, bytes]] = {}
        self._queued: list[tuple[str, str, bytes]] = []
        self._filed = threading.Lock()
        self._stop = threading.Event()
        self._thread = threading.Thread(target=self._run, name="viewer-decode", daemon=True)
        self._subs: list[Any] = []
        self._goal_pubs: dict[str, SeqPublisher] = {}
        self.received = 0
        self.decoded = 0
        self.absurd: dict[str, int] = {}  # topic -> well-formed samples refused as absurd

    def __enter__(self) -> LiveSource:
        self.start()
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()

    def start(self) -> None:
        head = self.prefix + "/"

        bridge = self.wire.name == "bridge"

        def on_sample(sample: Any) -> None:
            key = str(sample.key_expr)
            if bridge:
                if not key.startswith(head):
                    return
                parts = key[len(head) :].split("/")
                if len(parts) != 2:
                    return
                owner, topic = parts
            else:
                try:
                    owner, topic = self.wire.parse_key(key)
                except ValueError:
                    return
            if topic not in LATEST_ONLY and topic not in EVERY:
                return
            item = (owner, topic, sample.payload.to_bytes())
            with self._filed:
                self.received += 1
                if topic in LATEST_ONLY:
                    self._latest[key] = item
                else:
                    self._queued.append(item)

        # only the keys shown: cmd_vel and tf would cost callbacks for nothing
        self._subs = [self.session.declare_subscriber(key, on_sample) for key in self.key_exprs()]
        self._thread.start()

    def key_exprs(self) -> list[str]:
        """The key expressions subscribed to: the robot topics and world topics shown."""
        robot = [self.wire.all_robots_key(t) for t in ("pose", "scan", "filter", "goal")]
        world = [self.wire.world_key(t) for t in ("clock", "map", "events")]
        return robot + world

    def _run(self) -> None:
        period = 1.0 / self.rate_hz
        while not self._stop.is_set():
            t0 = time.monotonic()
            self.drain()
            self._stop.wait(max(0.0, period - (time.monotonic() - t0)))

    def drain(self) -> int:
        """Decode and ingest everything filed so far; return how many samples."""
        with self._filed:
            queued, self._queued = self._queued, []
            latest, self._latest = self._latest, {}
        items = queued + list(latest.values())
        for owner, topic, payload in items:
            if owner != keys.WORLD and not keys.is_valid_robot_name(owner):
                continue
            try:
                msg = decode(keys.message_type_for_topic(topic), payload)
            except Exception:  # a malformed sample: count it, keep going
                self.state.undecodable += 1
                continue
            bad = None if owner == keys.WORLD else absurd_reason(owner, topic, msg)
            if bad is not None:  # not shown: the last good one stays
                self.absurd[topic] = self.absurd.get(topic, 0) + 1
                if self.absurd[topic] == 1:
                    print(f"viewer: not showing a {topic} of {owner}: {bad}", file=sys.stderr)
                continue
            self.state.ingest(owner, topic, msg)
            self.decoded += 1
        return len(items)

    def publish_goal(self, robot: str, x: float, y: float) -> None:
        """Publish the goal (x, y) (m, world frame) of ``robot`` on its goal key.

        The world adopts it (and republishes it); the robot's agent drives there.
        """
        pub = self._goal_pubs.get(robot)
        if pub is None and self.wire.name != "bridge":
            if self._end is None:
                self._end = self.wire.open(self.session, "zencbf_viewer")
            pub = self._goal_pubs[robot] = self._end.publisher(robot, "goal")
        elif pub is None:
            pub = self._goal_pubs[robot] = SeqPublisher(
                self.session, keys.robot_key(self.prefix, robot, "goal")
            )
        pub.put(keys.point_msg(self.state.latest_time(), "world", float(x), float(y)))

    def close(self) -> None:
        """Stop the decoder thread and undeclare the subscription and publishers."""
        self._stop.set()
        if self._thread.is_alive():
            self._thread.join(timeout=2.0)
        for sub in self._subs:
            sub.undeclare()
        self._subs.clear()
        for pub in self._goal_pubs.values():
            pub.undeclare()
        self._goal_pubs.clear()
