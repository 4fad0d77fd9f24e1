"""``zencbf bench scale [--robots 4,8,...] [--duration S] [--controller NAME] [--md F]
[--png F]``: what each robot costs.

For each N, one N-robot circle swap through the real stack (router, world, N agent
processes, no recorder; lockstep), and per N:

* the lockstep loop's real-time factor (simulated s per wall s, start-up excluded);
* scan-to-command latency p50 and p99 (ms), from the world's summary;
* CPU seconds per robot-step, split into world, router and agents: each process's
  user + system time (``/proc/<pid>/stat``) between simulated times 1 s and
  ``duration - 1`` s, read when the world's clock passes them, divided by N x ticks;
* the agents' CPU per robot-step split by thread name (``--json`` only): Zenoh's
  ``rx-`` threads (which also run the agent's input callbacks), ``tx-``, ``app-``,
  ``net-``, and Python's own threads (the main thread and the controller's, named after
  the interpreter: Python 3.11 does not name OS threads);
* context switches per robot-step, split like the CPU time (every thread's voluntary and
  involuntary switches, ``/proc/<pid>/task/*/status``): how often a tick puts a thread
  to sleep and wakes it;
* the load average (1 min) after each run: the machine's other work slows every figure;
* resident memory per agent (MiB, ``VmRSS`` at the second reading), median over agents,
  and the part of it no other process shares (private pages, ``smaps_rollup``): the
  shared libraries' pages count in every agent's RSS but are in memory once.

``--controller tools.bench.null_controller:ZeroCommand`` runs agents that do nothing but
answer zero: what the stack costs with no filter at all. ``--md`` writes the table, with
the command, machine and commit; ``--png`` plots it.
Runs need the machine to themselves: another job beside them slows every figure.
"""

from __future__ import annotations

import argparse
import json
import os
import statistics
import sys
import threading
import time
from pathlib import Path
from typing import Any

from schemas.scenario import ScenarioError, parse_scenario
from schemas.wire import DEFAULT_WIRE, WIRES
from tools.bench.run import swap_radius
from tools.launch.controllers import with_controllers
from tools.launch.run import RunConfig, run_scenario
from tools.launch.scenario_gen import swap_scenario_toml

DEFAULT_ROBOTS = "4,8,16,32,64,128"
_TICK = os.sysconf("SC_CLK_TCK")


def process_cpu_s(pid: int) -> float | None:
    """User + system CPU seconds of ``pid`` so far, or None when it is gone (or a zombie,
    whose threads' times are no longer counted)."""
    try:
        fields = Path(f"/proc/{pid}/stat").read_text().rsplit(")", 1)[1].split()
    except OSError:
        return None
    if fields[0] in ("Z", "X"):
        return None
    return (int(fields[11]) + int(fields[12])) / _TICK


def process_private_mib(pid: int) -> float | None:
    """Memory only ``pid`` holds (MiB): its private clean and dirty pages
    (``/proc/<pid>/smaps_rollup``), what one more such process costs the machine; the
    libraries' pages it shares with the other agents are not in it. None when it is gone."""
    try:
        text = Path(f"/proc/{pid}/smaps_rollup").read_text()
    except OSError:
        return None
    kib = 0
    for line in text.splitlines():
        if line.startswith(("Private_Clean:", "Private_Dirty:")):
            kib += int(line.split()[1])
    return kib / 1024.0


def _thread_files(pid: int, name: str) -> list[str] | None:
    """The text of ``/proc/<pid>/task/<tid>/<name>`` of each of ``pid``'s live threads
    (threads that end meanwhile are left out), or None when the process is gone."""
    try:
        tasks = os.listdir(f"/proc/{pid}/task")
    except OSError:
        return None
    texts = []
    for tid in tasks:
        try:
            texts.append(Path(f"/proc/{pid}/task/{tid}/{name}").read_text())
        except OSError:
            continue  # the thread ended meanwhile
    return texts


def process_switches(pid: int) -> int | None:
    """Context switches (voluntary + involuntary) of all of ``pid``'s live threads so far,
    or None when it is gone: each one is a thread going to sleep or being preempted."""
    texts = _thread_files(pid, "status")
    if texts is None:
        return None
    total = 0
    for text in texts:
        for line in text.splitlines():
            if line.startswith(("voluntary_ctxt_switches:", "nonvoluntary_ctxt_switches:")):
                total += int(line.split()[1])
    return total


def thread_cpu_s(pid: int) -> dict[str, float]:
    """User + system CPU seconds of each of ``pid``'s live threads so far, summed by
    thread name with its digits dropped (``rx-0`` and ``rx-1`` count as ``rx-``); empty
    when the process is gone."""
    out: dict[str, float] = {}
    for text in _thread_files(pid, "stat") or []:
        name = text[text.index("(") + 1 : text.rindex(")")].rstrip("0123456789")
        fields = text.rsplit(")", 1)[1].split()
        out[name] = out.get(name, 0.0) + (int(fields[11]) + int(fields[12])) / _TICK
    return out


def process_rss_mib(pid: int) -> float | None:
    """Resident memory of ``pid`` (MiB), or None when it is gone."""
    try:
        for line in Path(f"/proc/{pid}/status").read_text().splitlines():
            if line.startswith("VmRSS:"):
                return int(line.split()[1]) / 1024.0
    except OSError:
        return None
    return None


class Sampler:
    """Reads every process's CPU time (and the agents' memory) when the world's clock
    passes two simulated times, from a Zenoh subscription to the run's clock.

    The subscription lives in a thread of its own, in a ``with zenoh.open(...)`` session
    closed by :meth:`close`. The world is started with ``--await-clock-subscriber``, so
    it does not tick before that subscription matches its clock publisher: the sampler
    sees every tick from the first.
    """

    #: wall seconds :meth:`on_start` waits for the subscription to be declared
    START_TIMEOUT_S = 60.0

    def __init__(self, t1: float, t2: float) -> None:
        self.t1, self.t2 = t1, t2
        self.readings: list[dict[str, Any]] = []
        self._launcher: Any = None
        self._lock = threading.Lock()
        self._ready = threading.Event()
        self._stop = threading.Event()
        self._error: BaseException | None = None
        self._thread: threading.Thread | None = None

    def on_start(self, launcher: Any) -> None:
        """The launcher's hook once every process is started: subscribe to the clock,
        and return when the subscription is declared (RuntimeError if it failed)."""
        self._launcher = launcher
        self._thread = threading.Thread(target=self._run, name="scale-sampler", daemon=True)
        self._thread.start()
        if not self._ready.wait(self.START_TIMEOUT_S) or self._error is not None:
            self.close()
            raise RuntimeError(
                f"bench scale: the sampler could not subscribe to the run's clock "
                f"({self._error or f'no session within {self.START_TIMEOUT_S:g} s'})"
            )

    #: wall seconds between two polls of the clock subscription's queue
    POLL_S = 0.002

    def _run(self) -> None:
        import zenoh

        from schemas.codec import decode
        from schemas.messages import Clock
        from schemas.wire import make_wire

        cfg = self._launcher.cfg
        wire = make_wire(cfg.wire, prefix=cfg.prefix, namespace=cfg.namespace)
        try:
            with zenoh.open(self._launcher.monitor_config()) as session:
                # A queue, not a Python callback: Zenoh's threads then hold no Python object
                # of this sampler, so nothing of it is left for them to release after the
                # session closes (one in ten 4,8-robot runs aborted at interpreter exit,
                # "FATAL: exception not rethrown", with a callback closed in this thread).
                sub = session.declare_subscriber(
                    wire.world_key("clock"), zenoh.handlers.FifoChannel(1024)
                )
                self._ready.set()
                while not self._stop.is_set():
                    sample = sub.try_recv()
                    if sample is None:
                        self._stop.wait(self.POLL_S)
                        continue
                    self._tick(decode(Clock, sample.payload.to_bytes()).clock.to_sec())
                sub.undeclare()
        except Exception as exc:  # reported by on_start, or seen as missing readings
            self._error = exc
        finally:
            self._ready.set()

    def _tick(self, t: float) -> None:
        with self._lock:
            due = (self.t1, self.t2)[len(self.readings)] if len(self.readings) < 2 else None
            if due is None or t < due:
                return
            self.readings.append(self._read(t))

    def _read(self, t: float) -> dict[str, Any]:
        cpu: dict[str, float] = {"world": 0.0, "router": 0.0, "agents": 0.0}
        switches: dict[str, int] = dict.fromkeys(cpu, 0)
        rss, private = [], []
        threads: dict[str, float] = {}
        gone: list[str] = []  # processes that had ended (their CPU time is lost)
        for child in self._launcher.children:
            role = "agents" if child.name.startswith("agent") else child.name
            if role not in cpu:
                continue
            used = process_cpu_s(child.proc.pid)
            if used is None:
                gone.append(child.name)
            cpu[role] += used or 0.0
            switches[role] += process_switches(child.proc.pid) or 0
            if role == "agents":
                rss.append(process_rss_mib(child.proc.pid) or 0.0)
                for name, used_s in thread_cpu_s(child.proc.pid).items():
                    threads[name] = threads.get(name, 0.0) + used_s
                private.append(process_private_mib(child.proc.pid) or 0.0)
        return {
            "t": t,
            "wall": time.monotonic(),
            "cpu": cpu,
            "switches": switches,
            "rss": rss,
            "private": private,
            "agent_threads": threads,
            "gone": gone,
        }

    def close(self) -> None:
        """Close the subscription's session (its thread ends)."""
        self._stop.set()
        if self._thread is not None:
            self._thread.join(timeout=10.0)
            self._thread = None


def measure(
    n: int, duration: float, wire: str = DEFAULT_WIRE, controller: str | None = None
) -> dict[str, Any]:
    """One N-robot swap through the stack on ``wire`` ("ros2" or "bridge"); its figures
    (see the module docstring). ``controller``: every agent's controller, any name
    ``zencbf run --variant`` takes (default the scenario's, ``ce-cbf``); e.g.
    ``tools.bench.null_controller:ZeroCommand`` for the stack's cost without a filter.

    Raises:
        ScenarioError: ``controller`` cannot be found or built.
    """
    text = swap_scenario_toml(n, swap_radius(n), name=f"swap{n}", duration=duration)
    scenario = parse_scenario(text, source=f"swap --n {n}")
    if controller is not None:
        scenario, _ = with_controllers(scenario, variant=controller)
    sampler = Sampler(1.0, duration - 1.0)
    cfg = RunConfig(scenario=scenario, progress=False, on_start=sampler.on_start, wire=wire)
    # The world waits for the sampler's subscription before tick 0 and runs the whole duration.
    cfg.extra_world_args = ["--run-to-end", "--await-clock-subscriber"]
    try:
        code, summary = run_scenario(cfg)
    except RuntimeError as exc:  # the sampler could not subscribe
        return {"robots": n, "error": str(exc)}
    finally:
        sampler.close()
    if summary is None or len(sampler.readings) < 2:
        return {"robots": n, "error": f"the run failed (exit {code}) or ended early"}
    a, b = sampler.readings
    gone = sorted(set(a["gone"]) | set(b["gone"]))
    if gone:
        return {"robots": n, "error": f"{', '.join(gone)} had ended at a reading"}
    ticks = (b["t"] - a["t"]) / scenario.dt
    per_step = {k: (b["cpu"][k] - a["cpu"][k]) / (n * ticks) * 1e3 for k in a["cpu"]}
    switches = {k: (b["switches"][k] - a["switches"][k]) / (n * ticks) for k in a["switches"]}
    threads = {
        name: (used - a["agent_threads"].get(name, 0.0)) / (n * ticks) * 1e3
        for name, used in sorted(b["agent_threads"].items())
    }
    return {
        "robots": n,
        "window_s": [a["t"], b["t"]],  # simulated times of the two readings
        "window_ticks": round(ticks),
        "realtime_factor": summary["realtime_factor"],
        "window_rtf": (b["t"] - a["t"]) / (b["wall"] - a["wall"]),
        "latency_p50_ms": summary["scan_to_command"]["p50_ms"],
        "latency_p99_ms": summary["scan_to_command"]["p99_ms"],
        "cpu_ms_per_robot_step": per_step,
        "cpu_ms_per_robot_step_total": sum(per_step.values()),
        "switches_per_robot_step": switches,
        # the agents' CPU ms per robot-step by thread name (a thread started in the
        # window counts from its start)
        "agent_threads_ms_per_robot_step": threads,
        "rss_mib_per_agent": statistics.median(b["rss"]) if b["rss"] else None,
        "private_mib_per_agent": statistics.median(b["private"]) if b["private"] else None,
        "timeouts": sum(r["timeouts"] for r in summary["robots"]),
        "load_average": os.getloadavg()[0],
    }


def table(rows: list[dict[str, Any]]) -> str:
    """The markdown table of :func:`measure` results."""
    lines = [
        "| agents | real-time factor | latency p50 / p99 (ms) | CPU ms per robot-step: world "
        "/ router / agents / all | context switches per robot-step: world / router / agents "
        "| RSS / private memory per agent (MiB) | load average |",
        "|---:|---:|---:|---:|---:|---:|---:|",
    ]
    for r in rows:
        if "error" in r:
            lines.append(f"| {r['robots']} | {r['error']} | | | | | |")
            continue
        c, w = r["cpu_ms_per_robot_step"], r["switches_per_robot_step"]
        lines.append(
            f"| {r['robots']} | {r['window_rtf']:.2f}x | {r['latency_p50_ms']:.1f} / "
            f"{r['latency_p99_ms']:.1f} | {c['world']:.3f} / {c['router']:.3f} / "
            f"{c['agents']:.3f} / {r['cpu_ms_per_robot_step_total']:.3f} | "
            f"{w['world']:.1f} / {w['router']:.1f} / {w['agents']:.1f} | "
            f"{r['rss_mib_per_agent']:.0f} / {r['private_mib_per_agent']:.0f} | "
            f"{r['load_average']:.1f} |"
        )
    return "\n".join(lines)


def plot(rows: list[dict[str, Any]], path: Path) -> None:
    """Real-time factor, latency, CPU per robot-step and memory per agent against the
    robot count."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    import matplotlib.ticker

    ok = [r for r in rows if "error" not in r]
    n = [r["robots"] for r in ok]
    fig, axes = plt.subplots(1, 4, figsize=(17, 3.8))
    axes[0].plot(n, [r["window_rtf"] for r in ok], "o-")
    axes[0].axhline(1.0, color="grey", lw=0.8)
    axes[0].set(xscale="log", yscale="log", xlabel="agent processes", ylabel="real-time factor")
    axes[1].plot(n, [r["latency_p50_ms"] for r in ok], "o-", label="p50")
    axes[1].plot(n, [r["latency_p99_ms"] for r in ok], "s--", label="p99")
    axes[1].set(xscale="log", yscale="log", xlabel="agent processes", ylabel="scan-to-command (ms)")
    axes[1].legend()
    bottom = [0.0] * len(ok)
    for role in ("world", "router", "agents"):
        vals = [r["cpu_ms_per_robot_step"][role] for r in ok]
        axes[2].bar([str(x) for x in n], vals, bottom=bottom, label=role)
        bottom = [a + b for a, b in zip(bottom, vals, strict=True)]
    axes[2].set(xlabel="agent processes", ylabel="CPU ms per robot-step")
    axes[2].legend()
    axes[3].plot(n, [r["rss_mib_per_agent"] for r in ok], "o-", label="RSS")
    axes[3].plot(n, [r["private_mib_per_agent"] for r in ok], "s--", label="private")
    axes[3].set(xscale="log", xlabel="agent processes", ylabel="MiB per agent", ylim=(0, None))
    axes[3].legend()
    for ax in (axes[0], axes[1], axes[3]):  # the N measured as ticks, no minor labels
        ax.set_xticks(n, [str(x) for x in n])
        ax.xaxis.set_minor_formatter(matplotlib.ticker.NullFormatter())
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("--robots", default=DEFAULT_ROBOTS, help=f"N values ({DEFAULT_ROBOTS})")
    parser.add_argument(
        "--duration", type=float, default=12.0, help="simulated seconds per run (12)"
    )
    parser.add_argument(
        "--wire", choices=WIRES, default=DEFAULT_WIRE, help=f"the wire (default {DEFAULT_WIRE})"
    )
    parser.add_argument(
        "--controller",
        metavar="NAME",
        help="every agent's controller, as `zencbf run --variant` (default ce-cbf); "
        "tools.bench.null_controller:ZeroCommand measures the stack without a filter",
    )
    parser.add_argument("--md", metavar="FILE", help="write the table (with machine and commit)")
    parser.add_argument("--png", metavar="FILE", help="write the plot")
    parser.add_argument("--json", action="store_true", help="print the results as JSON")


def main(args: argparse.Namespace) -> int:
    from tools.suite.suite import machine

    try:
        counts = [int(x) for x in args.robots.split(",") if x.strip()]
    except ValueError:
        print(f"error: --robots must be numbers, e.g. {DEFAULT_ROBOTS}", file=sys.stderr)
        return 2
    if args.duration <= 2.0 or not counts or min(counts) < 1:
        print("error: --duration must be > 2 s and --robots >= 1", file=sys.stderr)
        return 2
    rows = []
    load0 = os.getloadavg()[0]
    for n in counts:
        try:
            rows.append(measure(n, args.duration, args.wire, args.controller))
        except ScenarioError as exc:
            print(f"error: {exc}", file=sys.stderr)
            return 2
        print(table(rows[-1:]).splitlines()[-1], file=sys.stderr, flush=True)
    text = table(rows)
    if args.json:
        print(json.dumps(rows, indent=1))
    else:
        print(text)
    if args.md:
        m = machine()
        controller = f" --controller {args.controller}" if args.controller else ""
        head = (
            f"`zencbf bench scale --robots {args.robots} --duration {args.duration:g} "
            f"--wire {args.wire}{controller}` at "
            f"{time.strftime('%Y-%m-%d %H:%M')}, commit {m['commit']}; {m['cpu']}, "
            f"{m['cores']} cores, Python {m['python']}; load average (1 min) {load0:.1f} at "
            f"the start, {os.getloadavg()[0]:.1f} at the end, and after each N in the table\n\n"
        )
        Path(args.md).write_text(head + text + "\n")
    if args.png:
        plot(rows, Path(args.png))
    return 0
