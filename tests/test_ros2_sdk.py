"""zencbf on the ros2 wire, seen by an independent rmw_zenoh client (zenoh-ros2-sdk) in its
own process, and checked byte for byte at the Zenoh level (the SDK ignores attachments).

- During a run, ``zenoh-ros2 topic list -t`` lists every robot topic with its ROS 2 type,
  and the SDK's subscribers receive ``/tb0/scan``, ``/tb0/cmd_vel`` and ``/clock``.
- Every sample carries rmw_zenoh's 33-byte attachment (sequence from 1, GID of its
  publisher's token), on the keys and under the graph tokens rmw_zenoh would use.
- A foreign robot built only on the SDK (tests/ros2_sdk_client.py) is driven to its goal
  by an unchanged ``zencbf agent``.

Not run here: a real ROS 2 (see the README, "With ROS 2").
"""

from __future__ import annotations

import json
import os
import subprocess
import sys
import threading
import time
from pathlib import Path

import pytest
import zenoh

from schemas.definitions import ros2msg_definition
from schemas.ros2 import graph
from schemas.ros2.attachment import decode_attachment
from schemas.session import make_config
from schemas.wire import Ros2Wire
from tests.stack import spawn, stop
from tests.test_ros2_wire_format import ROS2_HASHES
from tools.launch.run import free_port

pytestmark = pytest.mark.stack

CLIENT = Path(__file__).with_name("ros2_sdk_client.py")
ROBOT_TOPICS = ("scan", "pose", "goal", "cmd_vel", "filter")
TYPES = {
    "scan": "sensor_msgs/msg/LaserScan",
    "pose": "geometry_msgs/msg/PoseStamped",
    "goal": "geometry_msgs/msg/PointStamped",
    "cmd_vel": "geometry_msgs/msg/TwistStamped",
    "filter": "zencbf_msgs/msg/FilterRecord",
}


def sdk_env(tmp: Path) -> dict[str, str]:
    """The SDK's environment: its home and cache in ``tmp`` (it writes both)."""
    (tmp / "home").mkdir(exist_ok=True)
    (tmp / "cache").mkdir(exist_ok=True)
    return dict(os.environ, HOME=str(tmp / "home"), ZENOH_ROS2_SDK_CACHE=str(tmp / "cache"))


def client_spec(port: int, mode: str, **extra) -> dict:
    """A spec for tests/ros2_sdk_client.py; the hashes are ROS 2's own, typed in, not ours."""
    types = sorted(ROS2_HASHES)
    return {
        "mode": mode,
        "port": port,
        "hashes": {t: "RIHS01_" + ROS2_HASHES[t] for t in types},
        "definitions": {t: ros2msg_definition(t) for t in types},
        **extra,
    }


def start_client(tmp: Path, spec: dict, name: str) -> subprocess.Popen:
    path = tmp / f"{name}.json"
    path.write_text(json.dumps(spec))
    return subprocess.Popen(
        [sys.executable, str(CLIENT), str(path)],
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
        env=sdk_env(tmp),
        stdin=subprocess.DEVNULL,
    )


def client_result(proc: subprocess.Popen, timeout: float = 90.0) -> dict:
    out, err = proc.communicate(timeout=timeout)
    assert proc.returncode == 0, err[-3000:]
    return json.loads(out.strip().splitlines()[-1])


class WireWatch:
    """A plain Zenoh session keeping every data sample's key and attachment, and the graph."""

    def __init__(self, endpoint: str) -> None:
        self.samples: dict[str, list[bytes | None]] = {}
        self.tokens: set[str] = set()
        self._lock = threading.Lock()
        self._session = zenoh.open(make_config(connect=[endpoint]))

        def on_data(sample: zenoh.Sample) -> None:
            att = sample.attachment
            with self._lock:
                self.samples.setdefault(str(sample.key_expr), []).append(
                    None if att is None else att.to_bytes()
                )

        def on_token(sample: zenoh.Sample) -> None:
            if sample.kind == zenoh.SampleKind.PUT:
                with self._lock:
                    self.tokens.add(str(sample.key_expr))

        self._subs = [
            self._session.declare_subscriber("0/**", on_data),
            self._session.liveliness().declare_subscriber("@ros2_lv/0/**", on_token),
        ]

    def close(self) -> None:
        self._session.close()


@pytest.fixture(scope="module")
def ros2_run(tmp_path_factory):
    """A realtime swap4 run on the ros2 wire, watched by the SDK and at the Zenoh level."""
    tmp = tmp_path_factory.mktemp("sdk")
    port = free_port()
    endpoint = f"tcp/127.0.0.1:{port}"
    router = spawn("router", "--listen", endpoint, log=tmp / "router.log")
    watch = WireWatch(endpoint)
    topics = {"/tb0/scan": TYPES["scan"], "/tb0/cmd_vel": TYPES["cmd_vel"]}
    topics["/clock"] = "rosgraph_msgs/msg/Clock"
    listener = start_client(
        tmp, client_spec(port, "listen", topics=topics, want=5, seconds=60), "l"
    )
    run = spawn(
        *("run", "swap4", "--wire", "ros2", "--realtime", "--connect", endpoint),
        *("--no-record", "--quiet", "--runs-dir", str(tmp), "--summary", str(tmp / "s.json")),
        log=tmp / "run.log",
    )
    listing = ""
    try:
        deadline = time.monotonic() + 30
        while time.monotonic() < deadline and "/tb3/filter" not in listing:
            done = subprocess.run(
                [str(Path(sys.executable).with_name("zenoh-ros2")), "--router", f"127.0.0.1:{port}"]
                + ["--no-daemon", "topic", "list", "-t"],
                capture_output=True,
                text=True,
                timeout=30,
                env=sdk_env(tmp),
                stdin=subprocess.DEVNULL,
            )
            listing = done.stdout
            time.sleep(0.3)
        heard = client_result(listener)
        run.wait(timeout=120)
    finally:
        stop(run, router)
        listener.kill()
        watch.close()
    return {
        "listing": listing,
        "heard": heard,
        "watch": watch,
        "code": run.returncode,
        "log": (tmp / "run.log").read_text(errors="replace"),
    }


def test_the_sdk_lists_every_robot_topic_with_its_ros2_type(ros2_run):
    lines = set(ros2_run["listing"].splitlines())
    for i in range(4):
        for topic in ROBOT_TOPICS:
            assert f"/tb{i}/{topic} [{TYPES[topic]}]" in lines, ros2_run["listing"]
    assert "/clock [rosgraph_msgs/msg/Clock]" in lines
    assert "/tf [tf2_msgs/msg/TFMessage]" in lines
    assert "/zencbf/events [zencbf_msgs/msg/WorldEvent]" in lines


def test_the_sdk_receives_scans_commands_and_the_clock(ros2_run):
    heard = ros2_run["heard"]
    assert heard["/tb0/scan"]["count"] >= 5, heard
    assert heard["/tb0/scan"]["first"]["n_ranges"] == 360
    assert (
        heard["/tb0/cmd_vel"]["count"] >= 5 and heard["/tb0/cmd_vel"]["first"]["frame_id"] == "tb0"
    )
    assert heard["/clock"]["count"] >= 5
    assert ros2_run["code"] == 0, ros2_run["log"][-3000:]


def test_every_sample_is_on_rmw_zenoh_keys_with_its_attachment(ros2_run):
    watch, wire = ros2_run["watch"], Ros2Wire()
    mp = {}  # data key -> the publisher token's GID
    for token in watch.tokens:
        ent = graph.parse_token(token)
        if ent.kind == "MP":
            mp.setdefault(wire.key_of_channel(ent.topic, ent.type_name), set()).add(
                graph.gid_of(token)
            )
    for i in range(4):
        for topic in ROBOT_TOPICS:
            key = wire.robot_key(f"tb{i}", topic)
            assert key in watch.samples, sorted(watch.samples)[:10]
    for key, atts in watch.samples.items():
        wire.parse_key(key)  # a key of the run, with the type and hash of its topic
        decoded = [decode_attachment(a) for a in atts]  # 33 bytes each, or it raises
        seqs = [d.seq for d in decoded]
        assert seqs == list(range(seqs[0], seqs[0] + len(seqs))), key  # one publisher, no gap
        assert {d.gid for d in decoded} <= mp[key], key  # the GID of its MP token
        assert all(d.timestamp_ns > 1.6e18 for d in decoded)


def test_the_graph_has_a_node_per_process_and_an_endpoint_per_topic(ros2_run):
    ents = [graph.parse_token(t) for t in ros2_run["watch"].tokens]
    nodes = {(e.namespace, e.node) for e in ents if e.kind == "NN"}
    assert {("/", "zencbf_world")} | {(f"/tb{i}", "zencbf_agent") for i in range(4)} <= nodes
    eps = {
        (e.kind, e.node, e.namespace, e.topic, e.type_name, e.qos) for e in ents if e.kind != "NN"
    }
    q = "::,:,:,:,,"
    for i in range(4):
        ns = f"/tb{i}"
        for topic in ("scan", "pose", "goal"):
            assert ("MP", "zencbf_world", "/", f"{ns}/{topic}", TYPES[topic], q) in eps
            assert ("MS", "zencbf_agent", ns, f"{ns}/{topic}", TYPES[topic], q) in eps
        for topic in ("cmd_vel", "filter"):
            assert ("MP", "zencbf_agent", ns, f"{ns}/{topic}", TYPES[topic], q) in eps
            assert ("MS", "zencbf_world", "/", f"{ns}/{topic}", TYPES[topic], q) in eps
    assert ("MP", "zencbf_world", "/", "/clock", "rosgraph_msgs/msg/Clock", q) in eps


PAPER = Path(__file__).resolve().parent.parent / "ros2" / "interfaces" / "tb3_paper.toml"


@pytest.mark.parametrize("interface", ["zencbf", "tb3_paper"])
def test_a_foreign_robot_on_the_sdk_is_driven_to_its_goal_by_an_unchanged_agent(
    tmp_path, interface
):
    """The robot speaks zencbf's topics, or the paper's TurtleBot3 interface (Pose2D on
    /tb3_0/pos, LaserScan on /tb3_0/scan_filtered, Twist on /tb3_0/cmd_vel, wall-clock
    stamps), which the agent is told by ros2/interfaces/tb3_paper.toml."""
    port = free_port()
    endpoint = f"tcp/127.0.0.1:{port}"
    router = spawn("router", "--listen", endpoint, log=tmp_path / "router.log")
    extra = ("--interfaces", str(PAPER)) if interface == "tb3_paper" else ()
    agent = spawn(
        *("agent", "--robot", "tb0", "--wire", "ros2", "--connect", endpoint, *extra),
        log=tmp_path / "agent.log",
    )
    spec = client_spec(port, "robot", robot="tb0", start=[0.0, 0.0, 0.0], goal=[0.6, 0.3], dt=0.05)
    spec.update(seconds=60.0, lookahead=0.06)
    if interface == "tb3_paper":
        spec.update(
            pose=["/tb3_0/pos", "geometry_msgs/msg/Pose2D"],
            scan="/tb3_0/scan_filtered",
            cmd_vel=["/tb3_0/cmd_vel", "geometry_msgs/msg/Twist"],
            wall_stamps=True,
        )
    robot = start_client(tmp_path, spec, "robot")
    try:
        result = client_result(robot, timeout=120)
    finally:
        stop(agent, router)
    log = (tmp_path / "agent.log").read_text(errors="replace")
    assert result["commands"] > 10, (result, log[-2000:])
    assert result["reached_at"] is not None, (result, log[-2000:])
    assert result["reached_at"] < 30.0
    print(f"foreign robot ({interface}): {result}")
