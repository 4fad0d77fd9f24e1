"""Across machines: router and world on one "host", the agents on another.

The two hosts are network namespaces this test makes (``ip netns add``), joined by a
veth pair with private addresses that exist only inside them: 10.200.0.1 (router and
world) and 10.200.0.2 (the four agents of ``swap4``). The agents reach the router only
over that link. The run must complete (world ``--summary``: every robot reached its
goal), once over plain TCP and once with the generated credentials and ACL
(:class:`tools.secure.config.SecureRun`), which is how agents run on other hosts by hand.

Skips, saying why, where namespaces cannot be made (not root, no ``ip``, EPERM).
The namespaces (and so the veth pair) are always deleted afterwards.
"""

from __future__ import annotations

import json
import os
import re
import shutil
import subprocess
import sys
from collections.abc import Iterator
from dataclasses import dataclass
from pathlib import Path

import pytest

from schemas.scenario import load_scenario
from schemas.wire import DEFAULT_WIRE
from tests.stack import logs, spawn, stop
from tools.secure.config import SecureRun

pytestmark = pytest.mark.stack

HOST_A, HOST_B = "10.200.0.1", "10.200.0.2"
PORT = 7447


@dataclass(frozen=True)
class Hosts:
    """Two namespaces: ``a`` holds HOST_A, ``b`` holds HOST_B."""

    a: str
    b: str


def _ip(*args: str) -> subprocess.CompletedProcess:
    return subprocess.run(["ip", *args], capture_output=True, text=True, timeout=30)


def _must(*args: str) -> None:
    proc = _ip(*args)
    if proc.returncode != 0:
        raise RuntimeError(f"ip {' '.join(args)} failed: {proc.stderr.strip()}")


def _remove_stale_namespaces() -> None:
    """Delete namespaces this test left behind in a run that was killed (its pid is gone)."""
    for line in _ip("netns", "list").stdout.splitlines():
        name = line.split()[0] if line.split() else ""
        m = re.fullmatch(r"zcbf(\d+)[ab]", name)
        if m and not Path(f"/proc/{m.group(1)}").exists():
            _ip("netns", "del", name)


@pytest.fixture
def hosts() -> Iterator[Hosts]:
    if shutil.which("ip") is None:
        pytest.skip("no `ip` command (install iproute2) to make network namespaces")
    if os.geteuid() != 0:
        pytest.skip("making network namespaces needs root")
    _remove_stale_namespaces()
    tag = f"zcbf{os.getpid()}"
    h = Hosts(a=f"{tag}a", b=f"{tag}b")
    made: list[str] = []
    try:
        for ns in (h.a, h.b):
            proc = _ip("netns", "add", ns)
            if proc.returncode != 0:
                pytest.skip(f"cannot make a network namespace here: {proc.stderr.strip()}")
            made.append(ns)
        veth_a, veth_b = f"{tag}va", f"{tag}vb"
        proc = _ip("link", "add", veth_a, "type", "veth", "peer", "name", veth_b)
        if proc.returncode != 0:
            pytest.skip(f"cannot make a veth pair here: {proc.stderr.strip()}")
        _must("link", "set", veth_a, "netns", h.a)
        _must("link", "set", veth_b, "netns", h.b)
        for ns, dev, addr in ((h.a, veth_a, HOST_A), (h.b, veth_b, HOST_B)):
            _must("-n", ns, "addr", "add", f"{addr}/24", "dev", dev)
            _must("-n", ns, "link", "set", dev, "up")
            _must("-n", ns, "link", "set", "lo", "up")
        yield h
    finally:
        for ns in made:  # deleting a namespace deletes its end of the veth pair, and so both
            _ip("netns", "del", ns)


def start(ns: str, log: Path, *args: str) -> subprocess.Popen:
    """``zencbf ARGS`` inside namespace ``ns`` (``ip netns exec`` execs it: same pid)."""
    return spawn(*args, log=log, prefix=("ip", "netns", "exec", ns))


def test_the_agents_namespace_reaches_the_router_host_over_the_veth_link(hosts: Hosts) -> None:
    own_addrs = _ip("-n", hosts.b, "-o", "addr", "show").stdout
    assert HOST_B in own_addrs and HOST_A not in own_addrs
    server = (
        "import socket\n"
        f"s = socket.create_server(({HOST_A!r}, {PORT}))\n"
        "print('listening', flush=True)\n"
        "c, _ = s.accept(); c.sendall(c.recv(64)[::-1]); c.close()\n"
    )
    client = (
        "import socket\n"
        f"c = socket.create_connection(({HOST_A!r}, {PORT}), timeout=10)\n"
        "c.sendall(b'olleh'); print(c.recv(64).decode())\n"
    )
    exec_in = ["ip", "netns", "exec"]
    with subprocess.Popen(
        [*exec_in, hosts.a, sys.executable, "-c", server], stdout=subprocess.PIPE, text=True
    ) as srv:
        try:
            assert srv.stdout is not None and srv.stdout.readline() == "listening\n"
            out = subprocess.run(
                [*exec_in, hosts.b, sys.executable, "-c", client],
                capture_output=True,
                text=True,
                timeout=30,
            )
            assert out.stdout.strip() == "hello", out.stderr
        finally:
            srv.kill()


@pytest.mark.parametrize("secure", [False, True], ids=["plain", "secure"])
def test_swap4_completes_with_agents_on_another_host(
    hosts: Hosts, tmp_path: Path, secure: bool
) -> None:
    scenario = load_scenario("swap4")
    scenario_file = tmp_path / "swap4.toml"
    scenario_file.write_text(scenario.source_text)
    summary = tmp_path / "summary.json"
    endpoint = f"tcp/{HOST_A}:{PORT}"
    if secure:
        sec = SecureRun.create(scenario, tmp_path / "sec", listen=endpoint, wire=DEFAULT_WIRE)
        router_zenoh = ["--zenoh-config", str(sec.router_config_path)]

        def zenoh_args(role: str) -> list[str]:
            return ["--zenoh-config", str(sec.client_config_path(role))]
    else:
        router_zenoh = ["--listen", endpoint]

        def zenoh_args(role: str) -> list[str]:
            return ["--connect", endpoint]

    procs = [start(hosts.a, tmp_path / "router.log", "router", *router_zenoh)]
    try:
        for r in scenario.robot_names():
            args = ["agent", "--robot", r, "--scenario", str(scenario_file)]
            procs.append(
                start(hosts.b, tmp_path / f"agent-{r}.log", *args, *zenoh_args(f"agent:{r}"))
            )
        world = start(
            hosts.a,
            tmp_path / "world.log",
            *("world", str(scenario_file), "--summary", str(summary), "--wait-agents", "60"),
            *zenoh_args("world"),
        )
        procs.append(world)
        assert world.wait(timeout=240) == 0, logs(tmp_path)
    finally:
        stop(*reversed(procs))
    result = json.loads(summary.read_text())
    assert [r["reached"] for r in result["robots"]] == [True] * 4, logs(tmp_path)
    assert result["success"] and result["contacts"] == 0
