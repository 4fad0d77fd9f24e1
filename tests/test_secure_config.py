"""What ``tools.secure.config`` writes: the ACL of a 4-robot run, file modes, passwords, configs."""

from __future__ import annotations

import json
import stat
from pathlib import Path

import pytest
import zenoh

from schemas.scenario import load_scenario
from tools.secure.config import EGRESS, INGRESS, Grant, SecureRun, grants_of, username

P = "zencbf"
ROBOTS = ["tb0", "tb1", "tb2", "tb3"]


def g(flow: str, message: str, *key_exprs: str) -> set[Grant]:
    return {Grant(flow, message, k) for k in key_exprs}


@pytest.fixture
def sec(tmp_path: Path) -> SecureRun:
    return SecureRun.create(load_scenario("swap4"), tmp_path / "sec", listen="tcp/127.0.0.1:7999")


def test_swap4_has_one_role_per_robot_and_the_fixed_roles(sec: SecureRun) -> None:
    assert sec.robots == ROBOTS
    assert sec.roles == ["world", "recorder", "viewer", "monitor"] + [f"agent:{r}" for r in ROBOTS]


def test_agent_acl_lists_exactly_its_own_keys(sec: SecureRun) -> None:
    expected = (
        g(INGRESS, "put", f"{P}/tb2/cmd_vel", f"{P}/tb2/filter")
        | g(INGRESS, "declare_subscriber", f"{P}/tb2/scan", f"{P}/tb2/pose", f"{P}/tb2/goal")
        | g(EGRESS, "put", f"{P}/tb2/scan", f"{P}/tb2/pose", f"{P}/tb2/goal")
        | g(
            EGRESS,
            "declare_subscriber",
            f"{P}/*/cmd_vel",
            f"{P}/*/filter",
            f"{P}/tb2/cmd_vel",
            f"{P}/tb2/filter",
        )
        | g(INGRESS, "liveliness_token", f"{P}/tb2/agent")
    )
    assert grants_of(sec.acl())["agent-tb2"] == expected


def test_world_acl_lists_every_robots_observations_and_commands(sec: SecureRun) -> None:
    obs = [f"{P}/{r}/{t}" for r in ROBOTS for t in ("scan", "pose", "goal")]
    inputs = [f"{P}/{r}/{t}" for r in ROBOTS for t in ("cmd_vel", "goal", "filter")]
    expected = (
        g(INGRESS, "put", *obs, f"{P}/world/**")
        | g(INGRESS, "declare_subscriber", f"{P}/*/cmd_vel", f"{P}/*/goal", f"{P}/*/filter")
        | g(EGRESS, "put", *inputs)
        | g(EGRESS, "declare_subscriber", f"{P}/**")
        | g(INGRESS, "declare_liveliness_subscriber", f"{P}/*/agent", f"{P}/@recorder")
        | g(EGRESS, "liveliness_token", *[f"{P}/{r}/agent" for r in ROBOTS], f"{P}/@recorder")
    )
    assert grants_of(sec.acl())["world"] == expected


def test_recorder_viewer_and_monitor_only_read_except_viewer_goals(sec: SecureRun) -> None:
    grants = grants_of(sec.acl())
    reads = g(INGRESS, "declare_subscriber", f"{P}/**") | g(EGRESS, "put", f"{P}/**")
    assert grants["recorder"] == reads | g(INGRESS, "liveliness_token", f"{P}/@recorder")
    goals = [f"{P}/{r}/goal" for r in ROBOTS]
    assert grants["viewer"] == reads | g(INGRESS, "put", *goals) | g(
        EGRESS, "declare_subscriber", f"{P}/*/goal", *goals
    )
    assert grants["monitor"] == g(INGRESS, "declare_subscriber", f"{P}/world/**") | g(
        EGRESS, "put", f"{P}/world/**"
    )


def test_acl_denies_by_default_and_names_one_subject_per_role(sec: SecureRun) -> None:
    acl = sec.acl()
    assert acl["enabled"] is True
    assert acl["default_permission"] == "deny"
    assert {r["permission"] for r in acl["rules"]} == {"allow"}
    assert sorted(s["usernames"][0] for s in acl["subjects"]) == sorted(
        username(r) for r in sec.roles
    )


def test_the_prefix_is_used_in_every_key(tmp_path: Path) -> None:
    sec = SecureRun.create(["a"], tmp_path / "s", prefix="lab/run7")
    keys = {grant.key_expr for gs in grants_of(sec.acl()).values() for grant in gs}
    assert keys and all(k.startswith("lab/run7/") for k in keys)


def test_files_are_private(sec: SecureRun) -> None:
    assert stat.S_IMODE(sec.workdir.stat().st_mode) == 0o700
    files = [sec.users_path, sec.router_config_path, *map(sec.client_config_path, sec.roles)]
    for f in files:
        assert stat.S_IMODE(f.stat().st_mode) == 0o600, f


def test_passwords_are_random_per_role_and_per_run(tmp_path: Path) -> None:
    a = SecureRun.create(ROBOTS, tmp_path / "a")
    b = SecureRun.create(ROBOTS, tmp_path / "b")
    assert len(set(a.passwords.values())) == len(a.roles)
    assert not set(a.passwords.values()) & set(b.passwords.values())
    assert all(len(pw) >= 24 for pw in a.passwords.values())


def test_users_file_holds_user_colon_password_per_role(sec: SecureRun) -> None:
    lines = sec.users_path.read_text().splitlines()
    assert sorted(lines) == sorted(":".join(sec.credentials(r)) for r in sec.roles)


def test_client_config_carries_its_credentials_and_the_endpoint(sec: SecureRun) -> None:
    conf = json.loads(sec.client_config_path("agent:tb1").read_text())
    assert conf["mode"] == "client"
    assert conf["connect"]["endpoints"] == ["tcp/127.0.0.1:7999"]
    usrpwd = conf["transport"]["auth"]["usrpwd"]
    assert (usrpwd["user"], usrpwd["password"]) == sec.credentials("agent:tb1")


def test_connect_endpoint_may_differ_from_listen(tmp_path: Path) -> None:
    sec = SecureRun.create(
        ROBOTS, tmp_path / "s", listen="tcp/0.0.0.0:7447", connect="tcp/10.200.0.1:7447"
    )
    assert json.loads(sec.router_config_path.read_text())["listen"]["endpoints"] == [
        "tcp/0.0.0.0:7447"
    ]
    assert json.loads(sec.client_config_path("world").read_text())["connect"]["endpoints"] == [
        "tcp/10.200.0.1:7447"
    ]


def test_every_generated_file_is_a_valid_zenoh_config(sec: SecureRun) -> None:
    for path in [sec.router_config_path, *map(sec.client_config_path, sec.roles)]:
        zenoh.Config.from_file(str(path))


def test_zenoh_args_name_the_roles_file(sec: SecureRun) -> None:
    assert sec.zenoh_args("router") == ["--zenoh-config", str(sec.router_config_path)]
    assert sec.zenoh_args("agent:tb3") == ["--zenoh-config", str(sec.workdir / "agent-tb3.json5")]


def test_an_unknown_role_is_refused_with_the_known_ones(sec: SecureRun) -> None:
    with pytest.raises(ValueError, match="agent:tb0"):
        sec.client_config_path("agent:tb9")
    with pytest.raises(ValueError, match="unknown role"):
        username("admin")


def test_tls_needs_tls_endpoints(tmp_path: Path) -> None:
    from tools.secure.config import TlsFiles

    tls = TlsFiles(tmp_path / "ca.pem", tmp_path / "c.pem", tmp_path / "k.pem")
    with pytest.raises(ValueError, match="tls/"):
        SecureRun.create(ROBOTS, tmp_path / "s", listen="tcp/127.0.0.1:7447", tls=tls)


def test_on_the_ros2_wire_an_agent_reaches_only_its_own_topics_and_node_tokens(
    tmp_path: Path,
) -> None:
    from schemas.wire import Ros2Wire

    sec = SecureRun.create(ROBOTS, tmp_path / "s", listen="tcp/127.0.0.1:7999", wire="ros2")
    w = Ros2Wire()
    key = w.robot_key
    expected = (
        g(INGRESS, "put", key("tb2", "cmd_vel"), key("tb2", "filter"))
        | g(INGRESS, "declare_subscriber", *(key("tb2", t) for t in ("scan", "pose", "goal")))
        | g(EGRESS, "put", *(key("tb2", t) for t in ("scan", "pose", "goal")))
        | g(
            EGRESS,
            "declare_subscriber",
            w.all_robots_key("cmd_vel"),
            w.all_robots_key("filter"),
            key("tb2", "cmd_vel"),
            key("tb2", "filter"),
        )
        | g(INGRESS, "liveliness_token", "@ros2_lv/0/*/*/*/*/%/%tb2/zencbf_agent/**")
    )
    grants = grants_of(sec.acl())
    assert grants["agent-tb2"] == expected
    world = grants["world"]
    assert Grant(INGRESS, "put", w.world_key("clock")) in world
    assert Grant(INGRESS, "liveliness_token", "@ros2_lv/0/*/*/*/*/%/%/zencbf_world/**") in world
    assert Grant(INGRESS, "declare_liveliness_subscriber", w.agents_token_expr) in world
    assert not any(k.key_expr.startswith(P + "/") for gs in grants.values() for k in gs)
