"""A ROS 2 client built only on zenoh-ros2-sdk (no zencbf code), run as its own process.

``python tests/ros2_sdk_client.py SPEC.json`` with SPEC::

    {"mode": "listen" | "robot", "port": 7447, "seconds": 20.0,
     "hashes": {"pkg/msg/Type": "RIHS01_..."}, "definitions": {"pkg/msg/Type": "..."},
     # listen: the topics to count, how many of each to wait for
     "topics": {"/tb0/scan": "sensor_msgs/msg/LaserScan"}, "want": 3,
     # robot: a simulated unicycle on the given topics, driven by whoever commands it
     "robot": "tb0", "start": [x, y, yaw], "goal": [x, y], "dt": 0.05, "lookahead": 0.06,
     # optional: the robot's own topics and types, and stamps from the wall clock
     "pose": ["/tb3_0/pos", "geometry_msgs/msg/Pose2D"], "scan": "/tb3_0/scan_filtered",
     "cmd_vel": ["/tb3_0/cmd_vel", "geometry_msgs/msg/Twist"], "wall_stamps": true}

Prints one JSON line with what it saw. ``listen`` counts the samples of each topic and
keeps a few fields of the first; ``robot`` publishes ``/<robot>/scan`` (LaserScan, no
returns), ``/<robot>/pose`` (PoseStamped) and ``/<robot>/goal`` (PointStamped), applies
each ``/<robot>/cmd_vel`` (TwistStamped) it receives, and reports where it ended and
when its look-ahead point first came within 0.05 m of the goal. It passes every
``type_hash`` explicitly (without one the SDK fetches definitions from the network).
"""

from __future__ import annotations

import json
import math
import os
import sys
import threading
import time

from zenoh_ros2_sdk import ROS2Publisher, ROS2Subscriber


def _sub(spec: dict, topic: str, type_name: str, callback) -> ROS2Subscriber:
    return ROS2Subscriber(
        topic=topic,
        msg_type=type_name,
        callback=callback,
        msg_definition=spec["definitions"][type_name],
        type_hash=spec["hashes"][type_name],
        router_port=spec["port"],
    )


def _pub(spec: dict, topic: str, type_name: str, node: str) -> ROS2Publisher:
    return ROS2Publisher(
        topic=topic,
        msg_type=type_name,
        msg_definition=spec["definitions"][type_name],
        type_hash=spec["hashes"][type_name],
        router_port=spec["port"],
        node_name=node,
    )


def listen(spec: dict) -> dict:
    seen: dict[str, dict] = {t: {"count": 0} for t in spec["topics"]}
    lock = threading.Lock()

    def on(topic: str):
        def callback(msg) -> None:
            with lock:
                entry = seen[topic]
                entry["count"] += 1
                if entry["count"] == 1:
                    entry["first"] = _fields(msg)

        return callback

    subs = [_sub(spec, t, ty, on(t)) for t, ty in spec["topics"].items()]
    deadline = time.monotonic() + spec["seconds"]
    while time.monotonic() < deadline:
        with lock:
            if all(e["count"] >= spec["want"] for e in seen.values()):
                break
        time.sleep(0.05)
    for s in subs:
        s.close()
    return seen


def _fields(msg) -> dict:
    out = {}
    for name in ("ranges", "header", "twist", "clock"):
        v = getattr(msg, name, None)
        if v is None:
            continue
        if name == "ranges":
            out["n_ranges"] = len(v)
        elif name == "header":
            out["frame_id"] = v.frame_id
            out["stamp"] = v.stamp.sec + v.stamp.nanosec * 1e-9
        elif name == "twist":
            out["v"] = float(v.linear.x)
            out["omega"] = float(v.angular.z)
        elif name == "clock":
            out["clock"] = v.sec + v.nanosec * 1e-9
    return out


def robot(spec: dict) -> dict:
    name, dt = spec["robot"], spec["dt"]
    x, y, yaw = spec["start"]
    gx, gy = spec["goal"]
    lock = threading.Lock()
    cmd = [0.0, 0.0]
    commands = 0

    def on_cmd(msg) -> None:
        nonlocal commands
        twist = getattr(msg, "twist", msg)  # TwistStamped or Twist
        with lock:
            cmd[:] = [float(twist.linear.x), float(twist.angular.z)]
            commands += 1

    node = f"{name}_base"
    pose_topic, pose_type = spec.get("pose", [f"/{name}/pose", "geometry_msgs/msg/PoseStamped"])
    cmd_topic, cmd_type = spec.get(
        "cmd_vel", [f"/{name}/cmd_vel", "geometry_msgs/msg/TwistStamped"]
    )
    scan_pub = _pub(spec, spec.get("scan", f"/{name}/scan"), "sensor_msgs/msg/LaserScan", node)
    pose_pub = _pub(spec, pose_topic, pose_type, node)
    goal_pub = _pub(spec, f"/{name}/goal", "geometry_msgs/msg/PointStamped", node)
    sub = _sub(spec, cmd_topic, cmd_type, on_cmd)
    types = scan_pub.session_mgr.store.types
    Time = types["builtin_interfaces/msg/Time"]
    Header = types["std_msgs/msg/Header"]
    Point = types["geometry_msgs/msg/Point"]
    Pose, Quaternion = (
        types.get("geometry_msgs/msg/Pose"),
        types.get("geometry_msgs/msg/Quaternion"),
    )
    import numpy as np

    rays = 360
    no_returns = np.full(rays, math.inf, dtype=np.float32)
    empty = np.zeros(0, dtype=np.float32)
    reached_at = None
    t = 0.0
    t0 = time.monotonic()
    steps = 0
    while time.monotonic() - t0 < spec["seconds"]:
        now = time.time() if spec.get("wall_stamps") else t
        sec = int(now)
        stamp = Time(sec=sec, nanosec=min(999_999_999, int(round((now - sec) * 1e9))))
        head = Header(stamp=stamp, frame_id="world")
        if steps % 20 == 0:
            goal_pub.publish(header=head, point=Point(x=gx, y=gy, z=0.0))
        scan_pub.publish(
            header=Header(stamp=stamp, frame_id=name),
            angle_min=0.0,
            angle_max=float(2 * math.pi * (rays - 1) / rays),
            angle_increment=float(2 * math.pi / rays),
            time_increment=0.0,
            scan_time=float(dt),
            range_min=0.0,
            range_max=0.5,
            ranges=no_returns,
            intensities=empty,
        )
        if pose_type == "geometry_msgs/msg/Pose2D":
            pose_pub.publish(x=x, y=y, theta=yaw)
        else:
            q = Quaternion(x=0.0, y=0.0, z=math.sin(yaw / 2), w=math.cos(yaw / 2))
            pose = Pose(position=Point(x=x, y=y, z=0.0), orientation=q)
            pose_pub.publish(header=head, pose=pose)
        time.sleep(dt)  # the robot's own clock: it moves in real time
        with lock:
            v, w = cmd
        x += v * math.cos(yaw) * dt
        y += v * math.sin(yaw) * dt
        yaw += w * dt
        t += dt
        steps += 1
        lx, ly = x + spec["lookahead"] * math.cos(yaw), y + spec["lookahead"] * math.sin(yaw)
        if reached_at is None and math.hypot(lx - gx, ly - gy) < 0.05:
            reached_at = t
            break
    for p in (scan_pub, pose_pub, goal_pub, sub):
        p.close()
    return {"x": x, "y": y, "yaw": yaw, "reached_at": reached_at, "commands": commands, "t": t}


def main() -> int:
    with open(sys.argv[1]) as f:
        spec = json.load(f)
    result = listen(spec) if spec["mode"] == "listen" else robot(spec)
    print(json.dumps(result), flush=True)
    return 0


if __name__ == "__main__":
    # The SDK's session threads outlive a failure: end the process either way.
    try:
        code = main()
    except BaseException:
        import traceback

        traceback.print_exc()
        sys.stderr.flush()
        os._exit(1)
    sys.stdout.flush()
    os._exit(code)
