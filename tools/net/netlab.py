"""Two "hosts" on one machine, and an impaired network between them.

:func:`lab` makes two network namespaces joined by a veth pair with private addresses that
exist only inside them (:data:`HOST_A` for router and world, :data:`HOST_B` for the agents),
and deletes them afterwards. Between them:

* loss: nftables in the agents' namespace drops ``numgen random mod 100 < N`` of the packets
  crossing the link, both ways (:func:`set_loss`);
* a partition: a drop-all nftables table, added and later deleted (:func:`partition`);
* delay and jitter: :mod:`tools.net.delay_relay`, a TCP relay in the router's namespace that
  holds each chunk ``delay +- jitter`` s, keeping order (this kernel has no ``tc netem``);
* two routers: one per namespace, linked; each agent connects to its local one.

:func:`run_swap4` runs the real processes of swap4 (router, world, one agent per robot)
across the namespaces under one :class:`Condition` and returns the world's summary.
Needs root, ``ip`` (iproute2) and ``nft`` (nftables); :func:`unavailable` says what is
missing. Only the namespaces' own addresses are ever used.
"""

from __future__ import annotations

import argparse
import json
import os
import re
import shutil
import subprocess
import sys
import time
from collections.abc import Iterator
from contextlib import contextmanager
from dataclasses import asdict, dataclass
from pathlib import Path

HOST_A, HOST_B = "10.201.0.1", "10.201.0.2"
ROUTER_PORT, RELAY_PORT = 7447, 7448
NFT_TABLE = "zencbf_netlab"
#: Zenoh's default lease (s): a link silent for longer is declared dead
ZENOH_LEASE_S = 10.0


@dataclass(frozen=True)
class Lab:
    """Two namespaces: ``a`` holds HOST_A (router, world), ``b`` holds HOST_B (agents)."""

    a: str
    b: str

    def exec_prefix(self, ns: str) -> tuple[str, ...]:
        """The command prefix running a program inside namespace ``ns``."""
        return ("ip", "netns", "exec", ns)


@dataclass(frozen=True)
class Condition:
    """The network between the agents and the router.

    ``delay_s`` one-way delay and ``jitter_s`` its +- uniform spread (s), through the relay;
    ``loss_pct`` packets dropped each way (%); ``partition_at_s`` (simulated s) and
    ``partition_s`` (wall s): the link cut for that long once the run's clock passes that
    time; ``two_routers``: a router in each namespace, linked, agents on their local one.
    """

    delay_s: float = 0.0
    jitter_s: float = 0.0
    loss_pct: float = 0.0
    partition_at_s: float | None = None
    partition_s: float = 0.0
    two_routers: bool = False

    def label(self) -> str:
        parts = []
        if self.delay_s or self.jitter_s:
            parts.append(f"{self.delay_s * 1e3:.0f}+-{self.jitter_s * 1e3:.0f} ms")
        if self.loss_pct:
            parts.append(f"{self.loss_pct:g} % loss")
        if self.partition_at_s is not None:
            parts.append(f"{self.partition_s:g} s partition")
        if self.two_routers:
            parts.append("two routers")
        return ", ".join(parts) or "no impairment"


def unavailable() -> str | None:
    """Why namespaces cannot be made here (None when they can)."""
    if os.geteuid() != 0:
        return "making network namespaces needs root"
    for tool, package in (("ip", "iproute2"), ("nft", "nftables")):
        if shutil.which(tool) is None:
            return f"no `{tool}` command (install {package})"
    return None


def _run(*cmd: str, stdin: str | None = None) -> subprocess.CompletedProcess:
    return subprocess.run(cmd, input=stdin, capture_output=True, text=True, timeout=30)


def _must(*cmd: str, stdin: str | None = None) -> None:
    proc = _run(*cmd, stdin=stdin)
    if proc.returncode != 0:
        raise RuntimeError(f"{' '.join(cmd)} failed: {proc.stderr.strip()}")


def _remove_stale() -> None:
    """Delete namespaces a killed run of this module left behind (their pid is gone)."""
    for line in _run("ip", "netns", "list").stdout.splitlines():
        name = line.split()[0] if line.split() else ""
        m = re.fullmatch(r"znl(\d+)[ab]", name)
        if m and not Path(f"/proc/{m.group(1)}").exists():
            _run("ip", "netns", "del", name)


@contextmanager
def lab() -> Iterator[Lab]:
    """Two namespaces joined by a veth pair (HOST_A/24 in ``a``, HOST_B/24 in ``b``), both
    with loopback up; deleted (and with them the pair) on leaving."""
    why = unavailable()
    if why is not None:
        raise RuntimeError(why)
    _remove_stale()
    tag = f"znl{os.getpid()}"
    made = []
    try:
        for ns in (f"{tag}a", f"{tag}b"):
            _must("ip", "netns", "add", ns)
            made.append(ns)
        the = Lab(*made)
        va, vb = f"{tag}va", f"{tag}vb"
        _must("ip", "link", "add", va, "type", "veth", "peer", "name", vb)
        _must("ip", "link", "set", va, "netns", the.a)
        _must("ip", "link", "set", vb, "netns", the.b)
        for ns, dev, addr in ((the.a, va, HOST_A), (the.b, vb, HOST_B)):
            _must("ip", "-n", ns, "addr", "add", f"{addr}/24", "dev", dev)
            _must("ip", "-n", ns, "link", "set", dev, "up")
            _must("ip", "-n", ns, "link", "set", "lo", "up")
        yield the
    finally:
        for ns in made:
            _run("ip", "netns", "del", ns)


def _nft(ns: str, script: str) -> None:
    _must("ip", "netns", "exec", ns, "nft", "-f", "-", stdin=script)


def set_loss(ns: str, percent: float) -> None:
    """Drop ``percent`` % (whole numbers) of the packets entering and leaving ``ns`` other
    than on loopback, independently (nftables ``numgen random mod 100 < N``)."""
    n = int(round(percent))
    if not 0 <= n <= 100:
        raise ValueError(f"loss must be in [0, 100] %, got {percent}")
    rules = "\n".join(
        f'  chain {hook} {{ type filter hook {hook} priority 0; {dev} != "lo" '
        f"numgen random mod 100 < {n} drop; }}"
        for hook, dev in (("input", "iifname"), ("output", "oifname"))
    )
    _nft(ns, f"table inet {NFT_TABLE}_loss {{\n{rules}\n}}\n")


def partition(ns: str) -> None:
    """Cut ``ns`` off: drop every packet in and out except on loopback (until :func:`heal`)."""
    rules = "\n".join(
        f'  chain {hook} {{ type filter hook {hook} priority -10; {dev} != "lo" drop; }}'
        for hook, dev in (("input", "iifname"), ("output", "oifname"))
    )
    _nft(ns, f"table inet {NFT_TABLE}_cut {{\n{rules}\n}}\n")


def heal(ns: str) -> None:
    """Undo :func:`partition`."""
    _must("ip", "netns", "exec", ns, "nft", "delete", "table", "inet", f"{NFT_TABLE}_cut")


def _spawn(lab_: Lab, ns: str, log: Path, *args: str) -> subprocess.Popen:
    out = open(log, "ab")  # noqa: SIM115 - the child owns it
    env = dict(os.environ, PYTHONUNBUFFERED="1")
    return subprocess.Popen(
        [*lab_.exec_prefix(ns), sys.executable, *args],
        stdout=out,
        stderr=out,
        stdin=subprocess.DEVNULL,
        env=env,
    )


def _stop(procs: list[subprocess.Popen]) -> None:
    for p in procs:
        if p.poll() is None:
            p.terminate()
    for p in procs:
        try:
            p.wait(timeout=10)
        except subprocess.TimeoutExpired:
            p.kill()
            p.wait()


def run_swap4(
    the: Lab,
    cond: Condition,
    workdir: Path,
    *,
    realtime: bool = True,
    duration: float = 60.0,
    timeout: float = 300.0,
) -> dict:
    """Run swap4 with router and world in ``the.a`` and the agents in ``the.b`` under
    ``cond``; return the world's summary with ``condition``, ``partition_wall_s`` and
    ``agents_connect`` (the endpoint the agents used) added.

    Raises:
        RuntimeError: the world did not finish within ``timeout`` wall seconds, or wrote no
            summary (the message names the logs in ``workdir``).

    Long on purpose: the processes start in an order that matters (routers, agents, clock watcher,
    world) and stop in reverse; one sequence keeps that order visible.
    """
    from schemas.scenario import load_scenario

    workdir.mkdir(parents=True, exist_ok=True)
    scenario_file = workdir / "swap4.toml"
    scenario_file.write_text(load_scenario("swap4").source_text)
    summary_file = workdir / "summary.json"
    clock_file = workdir / "clock.txt"
    cli = ("-m", "tools.cli")
    a_ep = f"tcp/{HOST_A}:{ROUTER_PORT}"
    local = f"tcp/127.0.0.1:{ROUTER_PORT}"
    procs: list[subprocess.Popen] = []
    for ns in (the.a, the.b):  # the rules of an earlier condition
        for t in ("loss", "cut"):
            _run("ip", "netns", "exec", ns, "nft", "delete", "table", "inet", f"{NFT_TABLE}_{t}")
    if cond.loss_pct:
        set_loss(the.b, cond.loss_pct)
    try:
        procs.append(
            _spawn(
                the,
                the.a,
                workdir / "router.log",
                *cli,
                "router",
                "--listen",
                a_ep,
                "--listen",
                local,
            )
        )
        agents_reach = a_ep
        if cond.delay_s or cond.jitter_s:
            relay = ("-m", "tools.net.delay_relay", "--listen", f"{HOST_A}:{RELAY_PORT}")
            relay += ("--target", f"127.0.0.1:{ROUTER_PORT}", "--delay", str(cond.delay_s))
            relay += ("--jitter", str(cond.jitter_s))
            procs.append(_spawn(the, the.a, workdir / "relay.log", *relay))
            agents_reach = f"tcp/{HOST_A}:{RELAY_PORT}"
        agent_connect = agents_reach
        if cond.two_routers:
            procs.append(
                _spawn(
                    the,
                    the.b,
                    workdir / "router-b.log",
                    *cli,
                    "router",
                    "--listen",
                    local,
                    "--connect",
                    agents_reach,
                )
            )
            agent_connect = local
        for r in ("tb0", "tb1", "tb2", "tb3"):
            procs.append(
                _spawn(
                    the,
                    the.b,
                    workdir / f"agent-{r}.log",
                    *cli,
                    "agent",
                    "--robot",
                    r,
                    "--scenario",
                    str(scenario_file),
                    "--connect",
                    agent_connect,
                    "--wire",
                    "bridge",  # the clock watcher below reads the bridge keys
                )
            )
        procs.append(
            _spawn(
                the,
                the.a,
                workdir / "clock.log",
                "-m",
                "tools.net.netlab",
                "clock",
                "--connect",
                local,
                "--out",
                str(clock_file),
            )
        )
        world_args = ["world", str(scenario_file), "--summary", str(summary_file)]
        world_args += ["--wait-agents", "120", "--duration", str(duration), "--connect", local]
        world_args += ["--wire", "bridge"]
        if realtime:
            world_args.append("--realtime")
        world = _spawn(the, the.a, workdir / "world.log", *cli, *world_args)
        procs.append(world)
        cut_wall = _partition_when_due(the, cond, world, clock_file)
        try:
            world.wait(timeout=timeout)
        except subprocess.TimeoutExpired:
            raise RuntimeError(
                f"the world did not end within {timeout} s; logs: {workdir}"
            ) from None
    finally:
        _stop(list(reversed(procs)))
    if not summary_file.exists():
        raise RuntimeError(f"the world wrote no summary; logs: {workdir}")
    summary = json.loads(summary_file.read_text())
    summary["condition"] = asdict(cond)
    summary["partition_wall_s"] = cut_wall
    summary["agents_connect"] = agent_connect
    return summary


def _partition_when_due(
    the: Lab, cond: Condition, world: subprocess.Popen, clock_file: Path
) -> float | None:
    """Cut the agents' namespace off once the run's clock passes ``cond.partition_at_s``,
    for ``cond.partition_s`` wall seconds; return how long it really was cut (s)."""
    if cond.partition_at_s is None:
        return None
    while world.poll() is None and _sim_time(clock_file) < cond.partition_at_s:
        time.sleep(0.05)
    if world.poll() is not None:
        return None
    t0 = time.monotonic()
    partition(the.b)
    try:
        time.sleep(cond.partition_s)  # a wall-clock outage is the condition itself
    finally:
        heal(the.b)
    return time.monotonic() - t0


def _sim_time(clock_file: Path) -> float:
    try:
        return float(clock_file.read_text() or 0.0)
    except (OSError, ValueError):
        return 0.0


def _clock_main(argv: list[str]) -> int:
    """``python -m tools.net.netlab clock --connect EP --out FILE``: keep the run's sim time in
    FILE (inside a namespace, where the caller cannot subscribe itself)."""
    import threading

    import zenoh

    from schemas.codec import DecodeError, decode
    from schemas.messages import Clock
    from schemas.session import make_config

    p = argparse.ArgumentParser(prog="python -m tools.net.netlab clock")
    p.add_argument("--connect", required=True)
    p.add_argument("--out", required=True)
    p.add_argument("--prefix", default="zencbf")
    args = p.parse_args(argv)
    latest = [0.0]

    def on_clock(sample: zenoh.Sample) -> None:
        try:
            latest[0] = decode(Clock, sample.payload).clock.to_sec()
        except DecodeError:
            pass

    stop = threading.Event()
    import signal

    signal.signal(signal.SIGTERM, lambda *_: stop.set())
    with zenoh.open(make_config(connect=[args.connect])) as session:
        session.declare_subscriber(f"{args.prefix}/world/clock", on_clock)
        while not stop.wait(0.1):
            tmp = args.out + ".tmp"
            Path(tmp).write_text(f"{latest[0]:.3f}")
            os.replace(tmp, args.out)
    return 0


if __name__ == "__main__":
    if sys.argv[1:2] == ["clock"]:
        sys.exit(_clock_main(sys.argv[2:]))
    print("usage: python -m tools.net.netlab clock --connect EP --out FILE", file=sys.stderr)
    sys.exit(2)
