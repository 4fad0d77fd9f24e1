"""Per-run credentials and a router access-control list derived from a scenario.

:class:`SecureRun` writes, into one private directory (mode 0700, files 0600):

* ``users.txt``: the router's ``user:password`` dictionary, one random password
  (:func:`secrets.token_urlsafe`) per role;
* ``router.json5``: a Zenoh router config with user/password authentication
  (``transport/auth/usrpwd/dictionary_file``) and ``access_control`` with
  ``default_permission: "deny"``, whose rules come from :func:`role_grants`;
* ``<role>.json5`` per role (``agent-tb0.json5`` for ``agent:tb0``): a client config
  with that role's ``user``/``password`` and the router's endpoint.

Roles (``<p>`` is the key prefix; the router enforces each on the session of its
user, ``ingress`` = from that process to the router, ``egress`` = from the router to it):

* ``agent:<robot>`` puts only ``<p>/<robot>/cmd_vel`` and ``<p>/<robot>/filter``,
  subscribes to and receives only ``<p>/<robot>/scan|pose|goal`` and declares only
  the liveliness token ``<p>/<robot>/agent``;
* ``world`` puts every robot's ``scan|pose|goal`` and ``<p>/world/**``, subscribes to
  ``<p>/*/cmd_vel|goal|filter`` and to the liveliness tokens ``<p>/*/agent``;
* ``recorder`` subscribes to ``<p>/**`` and puts nothing;
* ``viewer`` subscribes to ``<p>/**`` and puts robot goals;
* ``monitor`` (``zencbf run``'s progress line) subscribes to ``<p>/world/**``.

On the ros2 wire (:mod:`schemas.wire`) the same roles hold on rmw_zenoh's keys (the
run-wide ones are ``/clock``, ``/tf``, ``/zencbf/events|map``), and each process may
declare only its own node's graph tokens (``@ros2_lv/<domain>/*/*/*/*/%/<ns>/<node>/**``:
an agent those of ``/<robot>/zencbf_agent``); the world subscribes to the agents' node
tokens, which are their liveliness.

A Zenoh client sends a put to the router only when it knows of a matching
subscriber there (its publisher's matching status), and the router's ACL matches a
declaration's key expression by *inclusion*: a process learns of a subscriber
``<p>/*/cmd_vel`` only if one of its egress ``declare_subscriber`` keys includes
``<p>/*/cmd_vel``. So each role also gets egress ``declare_subscriber`` for the
subscriptions it publishes to (the agent: ``<p>/*/cmd_vel`` and ``<p>/*/filter``, the
world's); this lets it see declarations (key expressions), never data.

Usernames: ``world``, ``recorder``, ``viewer``, ``monitor`` and ``agent-<robot>``
(``-`` cannot occur in a robot name, so no robot can take another role's name).
"""

from __future__ import annotations

import base64
import json
import os
import secrets
from collections.abc import Iterable, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from schemas import keys

#: the roles that exist in every run besides one ``agent:<robot>`` per robot
FIXED_ROLES: tuple[str, ...] = ("world", "recorder", "viewer", "monitor")
INGRESS, EGRESS = "ingress", "egress"
#: the ACL message kinds of Zenoh 1.x that the generated rules use
PUT = "put"
DECLARE_SUBSCRIBER = "declare_subscriber"
LIVELINESS_TOKEN = "liveliness_token"
DECLARE_LIVELINESS_SUBSCRIBER = "declare_liveliness_subscriber"
#: the liveliness token chunk of an agent (``<prefix>/<robot>/agent``)
_OBSERVATIONS = ("scan", "pose", "goal")
_COMMANDS = ("cmd_vel", "filter")


@dataclass(frozen=True, order=True)
class Grant:
    """One allowed (flow, message kind, key expression) of a role."""

    flow: str
    message: str
    key_expr: str


@dataclass(frozen=True)
class TlsFiles:
    """A user-supplied TLS certificate (PEM files).

    ``ca``: the certificate of the authority that signed ``certificate`` (for a
    self-signed certificate, the certificate itself); clients check the router with it.
    ``certificate`` and ``private_key``: the router's certificate and key. The router's
    certificate must name the host clients connect to (subject alternative name).
    """

    ca: Path
    certificate: Path
    private_key: Path


def role_names(robots: Iterable[str]) -> list[str]:
    """Every role of a run with these robots: the fixed ones, then ``agent:<robot>``."""
    return [*FIXED_ROLES, *(f"agent:{keys.validate_robot_name(r)}" for r in robots)]


def username(role: str) -> str:
    """The Zenoh username of ``role`` (``agent:tb0`` -> ``agent-tb0``)."""
    if role in FIXED_ROLES:
        return role
    kind, _, robot = role.partition(":")
    if kind != "agent" or not robot:
        raise ValueError(
            f"unknown role {role!r}: use one of {', '.join(FIXED_ROLES)} or 'agent:<robot>'"
        )
    return f"agent-{keys.validate_robot_name(robot)}"


def role_grants(
    robots: Sequence[str], *, prefix: str = keys.DEFAULT_PREFIX, wire: Any = None
) -> dict[str, set[Grant]]:
    """What each role of a run may do at the router: role -> set of :class:`Grant`.

    Everything not granted is denied (the ACL's default permission is ``deny``).
    ``wire``: a :mod:`schemas.wire` wire (default the bridge layout of ``prefix``).
    """
    from schemas.wire import BridgeWire

    p = keys.validate_prefix(prefix)
    wire = wire or BridgeWire(p)
    robots = [keys.validate_robot_name(r) for r in robots]
    everything = wire.everything_key()
    ros2 = wire.name == "ros2"
    world_all = [wire.world_key(t) for t in keys.WORLD_TOPICS] if ros2 else [f"{p}/{keys.WORLD}/**"]

    def grants(flow: str, message: str, key_exprs: Iterable[str]) -> set[Grant]:
        return {Grant(flow, message, k) for k in key_exprs}

    def per_robot(topics: Iterable[str]) -> list[str]:
        return [wire.robot_key(r, t) for r in robots for t in topics]

    def agent_token(robot: str) -> str:
        if ros2:
            return wire.node_tokens_expr("zencbf_agent", robot=robot)
        return keys.agent_token_key(p, robot)

    wildcard = {t: wire.all_robots_key(t) for t in keys.ROBOT_TOPICS}
    world_subs = [wildcard["cmd_vel"], wildcard["goal"], wildcard["filter"]]
    out: dict[str, set[Grant]] = {
        "world": (
            grants(INGRESS, PUT, [*per_robot(_OBSERVATIONS), *world_all])
            | grants(INGRESS, DECLARE_SUBSCRIBER, world_subs)
            | grants(EGRESS, PUT, per_robot(("cmd_vel", "goal", "filter")))
            # the world publishes to everyone's subscriptions (agents, recorder, viewer)
            | grants(EGRESS, DECLARE_SUBSCRIBER, [everything])
            | grants(
                INGRESS,
                DECLARE_LIVELINESS_SUBSCRIBER,
                [wire.agents_token_expr, wire.recorder_token_key()],
            )
            | grants(
                EGRESS,
                LIVELINESS_TOKEN,
                [*(agent_token(r) for r in robots), wire.recorder_token_key()],
            )
        ),
        "recorder": grants(INGRESS, DECLARE_SUBSCRIBER, [everything])
        | grants(EGRESS, PUT, [everything])
        | grants(INGRESS, LIVELINESS_TOKEN, [wire.recorder_token_key()]),
        "viewer": (
            grants(INGRESS, DECLARE_SUBSCRIBER, [everything])
            | grants(EGRESS, PUT, [everything])
            | grants(INGRESS, PUT, per_robot(("goal",)))
            | grants(EGRESS, DECLARE_SUBSCRIBER, [wildcard["goal"], *per_robot(("goal",))])
        ),
        "monitor": grants(INGRESS, DECLARE_SUBSCRIBER, world_all) | grants(EGRESS, PUT, world_all),
    }
    if ros2:  # each process declares its own node's graph tokens
        out["world"] |= grants(INGRESS, LIVELINESS_TOKEN, [wire.node_tokens_expr("zencbf_world")])
        out["viewer"] |= grants(INGRESS, LIVELINESS_TOKEN, [wire.node_tokens_expr("zencbf_viewer")])
    for r in robots:
        own_obs = [wire.robot_key(r, t) for t in _OBSERVATIONS]
        own_cmd = [wire.robot_key(r, t) for t in _COMMANDS]
        out[f"agent:{r}"] = (
            grants(INGRESS, PUT, own_cmd)
            | grants(INGRESS, DECLARE_SUBSCRIBER, own_obs)
            | grants(EGRESS, PUT, own_obs)
            | grants(
                EGRESS, DECLARE_SUBSCRIBER, [wildcard["cmd_vel"], wildcard["filter"], *own_cmd]
            )
            | grants(INGRESS, LIVELINESS_TOKEN, [agent_token(r)])
        )
    return out


def access_control(grants_by_role: dict[str, set[Grant]]) -> dict[str, Any]:
    """The ``access_control`` section of a Zenoh 1.x router config for these grants.

    One subject per role (by username), one rule per (role, flow, message) and one
    policy per role; ``default_permission`` is ``deny``.
    """
    rules: list[dict[str, Any]] = []
    subjects: list[dict[str, Any]] = []
    policies: list[dict[str, Any]] = []
    for role, grants in grants_by_role.items():
        user = username(role)
        subjects.append({"id": user, "usernames": [user]})
        rule_ids = []
        for flow, message in sorted({(g.flow, g.message) for g in grants}):
            rule_id = f"{user}.{message}.{flow}"
            key_exprs = sorted(g.key_expr for g in grants if (g.flow, g.message) == (flow, message))
            rules.append(
                {
                    "id": rule_id,
                    "permission": "allow",
                    "flows": [flow],
                    "messages": [message],
                    "key_exprs": key_exprs,
                }
            )
            rule_ids.append(rule_id)
        policies.append({"id": f"{user}.policy", "subjects": [user], "rules": rule_ids})
    return {
        "enabled": True,
        "default_permission": "deny",
        "rules": rules,
        "subjects": subjects,
        "policies": policies,
    }


def grants_of(acl: dict[str, Any]) -> dict[str, set[Grant]]:
    """Read an ``access_control`` section back: username -> the grants its policies allow.

    The inverse of :func:`access_control` (keyed by username); it expands every
    policy's rules, so a test can compare a generated ACL with what is expected.
    """
    rules = {r["id"]: r for r in acl.get("rules", [])}
    subjects = {s["id"]: s for s in acl.get("subjects", [])}
    out: dict[str, set[Grant]] = {}
    for policy in acl.get("policies", []):
        for sid in policy["subjects"]:
            for user in subjects[sid].get("usernames", []):
                got = out.setdefault(user, set())
                for rid in policy["rules"]:
                    rule = rules[rid]
                    if rule.get("permission") != "allow":
                        continue
                    for flow in rule.get("flows", [INGRESS, EGRESS]):
                        for message in rule["messages"]:
                            got.update(Grant(flow, message, k) for k in rule["key_exprs"])
    return out


def _write_private(path: Path, text: str) -> None:
    """Write ``text`` to ``path`` readable by its owner only (0600), replacing it."""
    fd = os.open(path, os.O_WRONLY | os.O_CREAT | os.O_TRUNC, 0o600)
    try:
        os.fchmod(fd, 0o600)
        os.write(fd, text.encode())
    finally:
        os.close(fd)


def _b64_file(path: Path) -> str:
    try:
        return base64.b64encode(Path(path).read_bytes()).decode()
    except OSError as exc:
        raise ValueError(f"cannot read TLS file {path}: {exc.strerror}") from exc


@dataclass
class SecureRun:
    """The credentials and configs of one run, written under ``workdir``.

    Make one with :meth:`create`. ``router_config_path`` is for
    ``zencbf router --zenoh-config``; :meth:`client_config_path` gives each process's.
    """

    workdir: Path
    prefix: str
    listen: list[str]
    connect: list[str]
    robots: list[str]
    passwords: dict[str, str]
    tls: TlsFiles | None = None
    wire: str = "bridge"
    namespace: str = ""

    @classmethod
    def create(
        cls,
        scenario: Any,
        workdir: Path | str,
        *,
        listen: str | Sequence[str] = "tcp/127.0.0.1:7447",
        connect: str | Sequence[str] | None = None,
        prefix: str = keys.DEFAULT_PREFIX,
        tls: TlsFiles | None = None,
        wire: str = "bridge",
        namespace: str = "",
    ) -> SecureRun:
        """Generate fresh passwords and write every file for ``scenario``'s robots.

        ``scenario``: a :class:`schemas.scenario.Scenario` (or anything with
        ``robot_names()``), or a list of robot names. ``listen``: the router's
        endpoint(s); ``connect``: what clients dial (default: ``listen``; give it when
        the router listens on ``0.0.0.0`` or clients reach it by another name).
        ``tls``: a user-supplied certificate; the endpoints must then be ``tls/...``.
        ``wire``, ``namespace``: the wire the run speaks (``"bridge"`` or ``"ros2"``; the
        processes' own default is :data:`schemas.wire.DEFAULT_WIRE`, so pass it).
        """
        robots = (
            list(scenario.robot_names()) if hasattr(scenario, "robot_names") else list(scenario)
        )
        listen_l = [listen] if isinstance(listen, str) else list(listen)
        connect_l = (
            listen_l
            if connect is None
            else [connect]
            if isinstance(connect, str)
            else list(connect)
        )
        if not listen_l or not connect_l:
            raise ValueError("SecureRun needs at least one listen and one connect endpoint")
        if tls is not None:
            plain = [e for e in [*listen_l, *connect_l] if not e.startswith(("tls/", "quic/"))]
            if plain:
                raise ValueError(
                    f"with a TLS certificate every endpoint must be tls/...; got {plain}"
                )
        run = cls(
            workdir=Path(workdir),
            prefix=keys.validate_prefix(prefix),
            listen=listen_l,
            connect=connect_l,
            robots=robots,
            passwords={role: secrets.token_urlsafe(24) for role in role_names(robots)},
            tls=tls,
            wire=wire,
            namespace=namespace,
        )
        run.write()
        return run

    # ---- paths --------------------------------------------------------------------

    @property
    def roles(self) -> list[str]:
        """Every role of the run (see :func:`role_names`)."""
        return role_names(self.robots)

    @property
    def users_path(self) -> Path:
        return self.workdir / "users.txt"

    @property
    def router_config_path(self) -> Path:
        return self.workdir / "router.json5"

    def client_config_path(self, role: str) -> Path:
        """The client config of ``role`` (``"world"``, ``"agent:tb0"``, ...)."""
        self._check_role(role)
        return self.workdir / f"{username(role)}.json5"

    def zenoh_args(self, role: str) -> list[str]:
        """The command-line arguments giving a zencbf process ``role``'s config.

        ``role`` may also be ``"router"``: ``["--zenoh-config", <router.json5>]``.
        """
        path = self.router_config_path if role == "router" else self.client_config_path(role)
        return ["--zenoh-config", str(path)]

    def credentials(self, role: str) -> tuple[str, str]:
        """(username, password) of ``role``."""
        self._check_role(role)
        return username(role), self.passwords[role]

    def _check_role(self, role: str) -> None:
        if role not in self.passwords:
            raise ValueError(f"no role {role!r} in this run; roles: {', '.join(self.roles)}")

    # ---- contents -----------------------------------------------------------------

    def acl(self) -> dict[str, Any]:
        """The router's ``access_control`` section."""
        from schemas.wire import make_wire

        wire = make_wire(self.wire, prefix=self.prefix, namespace=self.namespace)
        return access_control(role_grants(self.robots, prefix=self.prefix, wire=wire))

    def router_config(self) -> dict[str, Any]:
        """The router's Zenoh config (what ``router.json5`` holds)."""
        conf: dict[str, Any] = {
            "mode": "router",
            "listen": {"endpoints": self.listen},
            "scouting": {"multicast": {"enabled": False}, "gossip": {"enabled": False}},
            "transport": {"auth": {"usrpwd": {"dictionary_file": str(self.users_path.resolve())}}},
            "access_control": self.acl(),
        }
        if self.tls is not None:
            conf["transport"]["link"] = {
                "tls": {
                    "listen_certificate": str(Path(self.tls.certificate).resolve()),
                    "listen_private_key": str(Path(self.tls.private_key).resolve()),
                }
            }
        return conf

    def client_config(self, role: str) -> dict[str, Any]:
        """The Zenoh client config of ``role`` (what its ``.json5`` file holds).

        It retries the router forever (``connect/timeout_ms: -1``), so start order does
        not matter; a wrong password therefore shows as a process that never starts.
        """
        user, password = self.credentials(role)
        conf: dict[str, Any] = {
            "mode": "client",
            "connect": {"endpoints": self.connect, "timeout_ms": -1},
            "scouting": {"multicast": {"enabled": False}, "gossip": {"enabled": False}},
            "transport": {"auth": {"usrpwd": {"user": user, "password": password}}},
        }
        if self.tls is not None:
            # inline, so the file alone is enough on another host
            conf["transport"]["link"] = {
                "tls": {"root_ca_certificate_base64": _b64_file(self.tls.ca)}
            }
        return conf

    def write(self) -> None:
        """(Re)write every file under ``workdir`` (directory 0700, files 0600)."""
        self.workdir.mkdir(parents=True, exist_ok=True)
        os.chmod(self.workdir, 0o700)
        lines = [f"{username(role)}:{pw}\n" for role, pw in self.passwords.items()]
        _write_private(self.users_path, "".join(lines))
        _write_private(self.router_config_path, json.dumps(self.router_config(), indent=2) + "\n")
        for role in self.roles:
            text = json.dumps(self.client_config(role), indent=2) + "\n"
            _write_private(self.client_config_path(role), text)
