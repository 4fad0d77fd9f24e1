"""``zencbf run SCENARIO``: a whole run through the real distributed stack.

Starts, as separate OS processes, a Zenoh router on a free loopback port, a recorder
(unless ``--no-record``), the world, and one agent per robot; shows progress; ends by
itself when the world ends the run (every goal reached, or the duration is over);
prints a per-robot table and exits 0 when the scenario's ``[expect]`` holds (or it has
none), 1 when not, 2 on errors (a broken scenario, the world or the recorder died), 3
when the run ended but a process it started died on the way (``process_failures`` in
the summary says which and when). Every child process ends with it, also on Ctrl-C.

An agent that dies does not end the run: the world brakes its robot, which stays an
obstacle for the others; with ``--respawn`` the launcher starts the agent again and it
drives on. A router that dies is started again on the same endpoint, and every process
reconnects by itself.

The children's output goes to a log file beside the recording
(``runs/<scenario>-<time>.log``).
"""

from __future__ import annotations

import argparse
import contextlib
import json
import math
import os
import signal
import socket
import subprocess
import sys
import tempfile
import threading
import time
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from agents.registry import add_set_argument
from schemas.scenario import Scenario, ScenarioError, load_scenario
from schemas.wire import DEFAULT_WIRE, add_wire_arguments, make_wire
from tools.launch.controllers import with_controllers

EXIT_OK, EXIT_EXPECT, EXIT_ERROR, EXIT_CHILD_DIED = 0, 1, 2, 3


def free_port() -> int:
    """A TCP port on 127.0.0.1 that nothing listens on right now."""
    with socket.socket(socket.AF_INET, socket.SOCK_STREAM) as s:
        s.bind(("127.0.0.1", 0))
        return int(s.getsockname()[1])


def zencbf_command(*args: str) -> list[str]:
    """The command line running ``zencbf ARGS`` with this interpreter."""
    return [sys.executable, "-m", "tools.cli", *args]


@dataclass
class Child:
    """One process the launcher started, and how to start it again."""

    name: str
    proc: subprocess.Popen
    args: list[str]
    essential: bool = True
    restarts: int = 0
    reported: bool = False
    ends_itself: bool = False  # exits 0 by itself at the end of the run (the recorder)


@dataclass
class RunConfig:
    """What :func:`run_scenario` does (see ``zencbf run --help``)."""

    scenario: Scenario
    realtime: bool = False
    record: Path | None = None
    log: Path | None = None
    endpoint: str | None = None
    prefix: str = "zencbf"
    wire: str = DEFAULT_WIRE  # "ros2" (rmw_zenoh) or "bridge", see schemas.wire
    namespace: str = ""  # ROS namespace of the ros2 wire
    progress: bool = True
    timeout: float | None = None
    extra_world_args: list[str] = field(default_factory=list)
    extra_agent_args: dict[str, list[str]] = field(default_factory=dict)
    view: bool = False
    view_port: int = 8080
    respawn: bool = False
    secure: bool = False
    view_wait: bool = True
    on_summary: Any = None
    on_start: Any = None  # called with the Launcher once every process is started


class Launcher:
    """Starts and supervises the processes of one run."""

    def __init__(self, cfg: RunConfig, workdir: Path) -> None:
        self.cfg = cfg
        self.workdir = workdir
        self.children: list[Child] = []
        port = free_port()
        self.endpoint = cfg.endpoint or f"tcp/127.0.0.1:{port}"
        self.scenario_file = workdir / f"{cfg.scenario.name}.toml"
        self.scenario_file.write_text(cfg.scenario.source_text)
        self.summary_file = workdir / "summary.json"
        self.viewer_url_file = workdir / "viewer.url"
        self.secure = None
        if cfg.secure:
            from tools.secure.config import SecureRun

            # Per-run logins and an ACL from the scenario; deleted with the run's directory.
            self.secure = SecureRun.create(
                cfg.scenario,
                workdir / "secure",
                listen=self.endpoint,
                prefix=cfg.prefix,
                wire=cfg.wire,
                namespace=cfg.namespace,
            )
        log_path = cfg.log or workdir / "run.log"
        self.log = open(log_path, "ab", buffering=0)  # noqa: SIM115 - closed in close()
        self.log_path = log_path

    def _popen(self, args: list[str]) -> subprocess.Popen:
        env = dict(os.environ, PYTHONUNBUFFERED="1")
        return subprocess.Popen(
            zencbf_command(*args),
            stdin=subprocess.DEVNULL,
            stdout=self.log,
            stderr=self.log,
            env=env,
            start_new_session=True,  # Ctrl-C reaches the launcher only; it stops the rest
        )

    def start(self, name: str, args: list[str], *, essential: bool = True) -> Child:
        child = Child(name, self._popen(args), args, essential)
        self.children.append(child)
        return child

    def restart(self, child: Child) -> None:
        """Start ``child``'s command again in place of the process that ended."""
        child.proc = self._popen(child.args)
        child.restarts += 1
        child.reported = False

    def start_all(self) -> Child:
        """Start router, recorder, agents and world; return the world's child."""
        cfg = self.cfg
        conn = self.zenoh_args
        if cfg.endpoint is None:
            if self.secure is not None:
                self.start("router", ["router", *self.secure.zenoh_args("router")])
            else:
                self.start("router", ["router", "--listen", self.endpoint])
        if cfg.record is not None:
            cfg.record.parent.mkdir(parents=True, exist_ok=True)
            rec_args = ["record", "-o", str(cfg.record), "--scenario", str(self.scenario_file)]
            run_params = {
                "scenario": cfg.scenario.name,
                "clock": "realtime" if cfg.realtime else "lockstep",
                "duration": cfg.scenario.duration,
                "prefix": cfg.prefix,
                "wire": cfg.wire,
                "endpoint": self.endpoint,
                "started": time.strftime("%Y-%m-%dT%H:%M:%S%z"),
                "robot_params": {
                    r.name: cfg.scenario.robot_params(r.name) for r in cfg.scenario.robots
                },
            }
            rec_args += ["--meta", f"run={json.dumps(run_params)}"]
            rec_args += ["--quiet", "--until-run-finished", *conn("recorder")]
            self.start("recorder", rec_args, essential=False).ends_itself = True
        if cfg.view:
            view_args = ["view", *conn("viewer"), "--port", str(cfg.view_port)]
            view_args += ["--url-file", str(self.viewer_url_file)]
            self.start("viewer", view_args, essential=False)
        for r in cfg.scenario.robots:
            extra = cfg.extra_agent_args.get(r.name, [])
            args = ["agent", "--robot", r.name, "--scenario", str(self.scenario_file)]
            args += conn(f"agent:{r.name}")
            self.start(f"agent {r.name}", [*args, *extra])
        world_args = ["world", str(self.scenario_file), "--summary", str(self.summary_file)]
        world_args += ["--clock", "realtime" if cfg.realtime else "lockstep"]
        if cfg.record is not None:
            world_args.append("--await-recorder")  # the log holds the run from tick 0
        if cfg.timeout is not None:
            world_args += ["--timeout", str(cfg.timeout)]
        return self.start("world", [*world_args, *conn("world"), *cfg.extra_world_args])

    def zenoh_args(self, role: str) -> list[str]:
        """How the child of ``role`` reaches the router: endpoint, or its secure config."""
        wire = ["--prefix", self.cfg.prefix, "--wire", self.cfg.wire]
        if self.cfg.namespace:
            wire += ["--namespace", self.cfg.namespace]
        if self.secure is not None:
            return [*self.secure.zenoh_args(role), *wire]
        return ["--connect", self.endpoint, *wire]

    def monitor_config(self) -> Any:
        """The Zenoh config of the launcher's own progress display."""
        from schemas.session import make_config

        if self.secure is not None:
            return make_config(config_file=str(self.secure.client_config_path("monitor")))
        return make_config(connect=[self.endpoint])

    def newly_dead(self) -> list[Child]:
        """Children other than the world that exited since the last call."""
        dead = []
        for c in self.children:
            if c.name != "world" and not c.reported and c.proc.poll() is not None:
                c.reported = True
                if not (c.ends_itself and c.proc.returncode == 0):
                    dead.append(c)
        return dead

    def wait_recorder(self, timeout: float = 10.0) -> None:
        """After the world ended: let the recorder take the run's last messages (it stops
        by itself once it has the ``run_finished`` event) before anything else stops."""
        for c in self.children:
            if c.name == "recorder" and c.proc.poll() is None:
                with contextlib.suppress(subprocess.TimeoutExpired):
                    c.proc.wait(timeout=timeout)

    def stop_all(self, *, grace: float = 3.0, keep: tuple[str, ...] = ()) -> None:
        """SIGTERM every child still running but ``keep`` (recorder last), then SIGKILL."""
        stopping = [c for c in self.children if c.name not in keep]
        order = [c for c in stopping if c.name != "recorder"]
        order += [c for c in stopping if c.name == "recorder"]
        for c in order:
            if c.proc.poll() is None:
                with contextlib.suppress(ProcessLookupError):
                    c.proc.send_signal(signal.SIGTERM)
            if c.name in ("recorder", "world"):
                with contextlib.suppress(subprocess.TimeoutExpired):
                    c.proc.wait(timeout=grace)
        deadline = time.monotonic() + grace
        for c in stopping:
            left = max(0.0, deadline - time.monotonic())
            try:
                c.proc.wait(timeout=left)
            except subprocess.TimeoutExpired:
                c.proc.kill()
                c.proc.wait()

    def close(self) -> None:
        self.log.close()

    def log_tail(self, lines: int = 20) -> str:
        try:
            text = self.log_path.read_text(errors="replace")
        except OSError:
            return ""
        return "\n".join(text.splitlines()[-lines:])


class Progress:
    """Shows sim time and robots at goal, from the world's clock and events on Zenoh."""

    def __init__(self, conf: Any, prefix: str, duration: float, n_robots: int, wire=None) -> None:
        """``wire``: a :mod:`schemas.wire` wire (default the bridge layout of ``prefix``)."""
        from schemas.wire import BridgeWire

        self.conf, self.prefix = conf, prefix
        self.wire = wire or BridgeWire(prefix)
        self.duration, self.n = duration, n_robots
        self.sim_t = 0.0
        self.reached: set[str] = set()
        self._stop = threading.Event()
        self._thread = threading.Thread(target=self._run, daemon=True)
        self._tty = sys.stderr.isatty()
        self._last_print = -math.inf

    def start(self) -> None:
        self._thread.start()

    def _run(self) -> None:
        import zenoh

        from schemas.codec import DecodeError, decode
        from schemas.messages import Clock, WorldEvent

        def on_clock(sample: zenoh.Sample) -> None:
            with contextlib.suppress(DecodeError):
                self.sim_t = decode(Clock, sample.payload).clock.to_sec()

        def on_event(sample: zenoh.Sample) -> None:
            with contextlib.suppress(DecodeError):
                ev = decode(WorldEvent, sample.payload)
                if ev.kind == "goal_reached":
                    self.reached.add(ev.robot)

        with zenoh.open(self.conf) as session:
            session.declare_subscriber(self.wire.world_key("clock"), on_clock)
            session.declare_subscriber(self.wire.world_key("events"), on_event)
            while not self._stop.wait(0.25):
                self.show()

    def show(self, final: bool = False) -> None:
        line = f"sim {self.sim_t:6.2f} / {self.duration:g} s   at goal {len(self.reached)}/{self.n}"
        now = time.monotonic()
        if self._tty:
            print("\r" + line, end="\n" if final else "", file=sys.stderr, flush=True)
        elif final or now - self._last_print >= 5.0:
            print(line, file=sys.stderr, flush=True)
            self._last_print = now

    def stop(self) -> None:
        self._stop.set()
        self._thread.join(timeout=3.0)


def format_table(summary: dict) -> str:
    """The per-robot table ``zencbf run`` and ``zencbf report`` print."""
    head = (
        f"{'robot':<8} {'variant':<13} {'reached':>7} {'t_reach':>8} {'min_clr':>8} "
        f"{'contacts':>8} {'path':>6} {'circ_s':>7} {'lost':>4} {'rejoin':>6}"
    )
    rows = [head, "-" * len(head)]
    for r in summary["robots"]:
        t = "-" if r.get("t_reach") is None else f"{r['t_reach']:.2f}"
        rows.append(
            f"{r['name']:<8} {r.get('variant', ''):<13} {'yes' if r['reached'] else 'no':>7} "
            f"{t:>8} {r['min_clearance']:8.3f} {r['contacts']:8d} {r['path_length']:6.2f} "
            f"{r.get('circulation_s', 0.0):7.2f} {r.get('agent_lost', 0):4d} "
            f"{r.get('restarts', 0):6d}"
        )
    ok = "success" if summary["success"] else "FAILED"
    rows.append(
        f"{summary['scenario']}: {ok}; sim {summary['sim_s']:.2f} s in {summary['wall_s']:.2f} s "
        f"wall; contacts {summary['contacts']}"
    )
    for v in summary.get("violations", []):
        rows.append(f"expect violated: {v}")
    for f in summary.get("process_failures", []):
        rows.append(
            f"process died: {f['process']} (status {f['status']}) at {f['wall_s']:.1f} s wall"
        )
    return "\n".join(rows)


def run_scenario(cfg: RunConfig) -> tuple[int, dict | None]:
    """Run ``cfg`` to its end; return (exit code, summary or None on error)."""
    t0 = time.monotonic()
    interrupted = threading.Event()
    failures: list[dict] = []
    previous = signal.signal(signal.SIGINT, lambda *_: interrupted.set())
    prev_term = signal.signal(signal.SIGTERM, lambda *_: interrupted.set())
    with tempfile.TemporaryDirectory(prefix="zencbf-run-") as tmp:
        launcher = Launcher(cfg, Path(tmp))
        progress = None
        failure: str | None = "did not start"
        viewer_url = None
        try:
            world = launcher.start_all()
            if cfg.on_start is not None:
                cfg.on_start(launcher)
            if cfg.progress:
                progress = Progress(
                    launcher.monitor_config(),
                    cfg.prefix,
                    cfg.scenario.duration,
                    len(cfg.scenario.robots),
                    make_wire(cfg.wire, prefix=cfg.prefix, namespace=cfg.namespace),
                )
                progress.start()
            failure = None
            while world.proc.poll() is None:
                if interrupted.is_set():
                    failure = "interrupted"
                    break
                for dead in launcher.newly_dead():
                    failures.append(
                        {
                            "process": dead.name,
                            "status": dead.proc.returncode,
                            "wall_s": round(time.monotonic() - t0, 3),
                        }
                    )
                    what = f"{dead.name} exited with status {dead.proc.returncode}"
                    if dead.name == "router" or (cfg.respawn and dead.name.startswith("agent")):
                        print(f"warning: {what}; starting it again", file=sys.stderr)
                        launcher.restart(dead)
                    elif dead.essential and not dead.name.startswith("agent"):
                        failure = what
                    else:
                        print(f"warning: {what}; the run goes on", file=sys.stderr)
                if failure is not None:
                    break
                if cfg.view and viewer_url is None and launcher.viewer_url_file.exists():
                    viewer_url = launcher.viewer_url_file.read_text().strip()
                    print(f"viewer: {viewer_url}", file=sys.stderr, flush=True)
                time.sleep(0.05)
            if failure is None and world.proc.returncode != 0:
                failure = f"world exited with status {world.proc.returncode}"
        finally:
            if progress is not None:
                progress.stop()
                progress.show(final=True)
            if failure is None:
                launcher.wait_recorder()
            launcher.stop_all(keep=("viewer",) if cfg.view and failure is None else ())
            launcher.close()
            signal.signal(signal.SIGINT, previous)
            signal.signal(signal.SIGTERM, prev_term)
        code, summary = _outcome(cfg, launcher, failure, failures, t0)
        if cfg.on_summary is not None and summary is not None:
            cfg.on_summary(summary)
        if cfg.view and failure is None:
            _keep_viewer(launcher, viewer_url, wait=cfg.view_wait)
        return code, summary


def _keep_viewer(launcher: Launcher, url: str | None, *, wait: bool) -> None:
    """After the run: leave the viewer up until Ctrl-C (when ``wait``), then stop it."""
    viewer = next((c for c in launcher.children if c.name == "viewer"), None)
    if viewer is None:
        return
    if wait and viewer.proc.poll() is None:
        where = url or "its URL (see the log)"
        print(f"the viewer stays at {where}; Ctrl-C to stop it", file=sys.stderr, flush=True)
        with contextlib.suppress(KeyboardInterrupt):
            viewer.proc.wait()
    launcher.stop_all()


def _outcome(
    cfg: RunConfig, launcher: Launcher, failure: str | None, failures: list[dict], t0: float
) -> tuple[int, dict | None]:
    """Exit code and summary of a finished run."""
    if failure is not None:
        print(f"error: {failure}; the run stopped. Log: {launcher.log_path}", file=sys.stderr)
        tail = launcher.log_tail()
        if tail:
            print(tail, file=sys.stderr)
        return (130 if failure == "interrupted" else EXIT_ERROR), None
    try:
        summary = json.loads(launcher.summary_file.read_text())
    except (OSError, json.JSONDecodeError) as exc:
        print(f"error: the world wrote no summary ({exc})", file=sys.stderr)
        return EXIT_ERROR, None
    summary["world_wall_s"] = summary.get("wall_s")
    summary["wall_s"] = time.monotonic() - t0
    summary["record"] = str(cfg.record) if cfg.record else None
    summary["log"] = str(cfg.log) if cfg.log else None
    summary["endpoint"] = launcher.endpoint
    summary["process_failures"] = failures
    if failures:
        return EXIT_CHILD_DIED, summary
    return (EXIT_OK if summary["expect_ok"] else EXIT_EXPECT), summary


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("scenario", help="built-in scenario name (see `zencbf scenarios`) or path")
    parser.add_argument(
        "--variant",
        help="controller for every robot (overrides the file): a built-in (ce-cbf, "
        "ce-cbf-paper, circulation, cbf-qp), module.path:ClassName or an entry-point name",
    )
    add_set_argument(parser, scope="every robot")
    parser.add_argument("--duration", type=float, help="simulated seconds (overrides the file)")
    parser.add_argument(
        "--lidar-model", help='LiDAR fault model for every robot, e.g. "robotarium" (overrides)'
    )
    parser.add_argument("--lidar-seed", type=int, help="seed of the LiDAR fault model")
    parser.add_argument(
        "--realtime", action="store_true", help="wall-clock rate instead of lockstep"
    )
    parser.add_argument("--timeout", type=float, help="see `zencbf world --help`")
    parser.add_argument("--summary", metavar="FILE.json", help="write the summary as JSON here")
    parser.add_argument("--record", metavar="FILE.mcap", help="record into this file")
    parser.add_argument(
        "--no-record",
        action="store_true",
        help="do not record (default: runs/<scenario>-<time>.mcap)",
    )
    parser.add_argument("--runs-dir", default="runs", help="where recordings and logs go (runs/)")
    parser.add_argument(
        "--view", action="store_true", help="serve the browser viewer during the run"
    )
    parser.add_argument("--port", type=int, default=8080, help="viewer port with --view (8080)")
    parser.add_argument(
        "--no-view-wait",
        action="store_true",
        help="with --view, stop the viewer with the run (it stays until Ctrl-C on a terminal)",
    )
    parser.add_argument(
        "--connect",
        metavar="ENDPOINT",
        help="use this existing router instead of starting one (e.g. tcp/127.0.0.1:7447)",
    )
    parser.add_argument("--prefix", default="zencbf", help="key prefix of this run")
    parser.add_argument(
        "--respawn", action="store_true", help="start an agent again when its process dies"
    )
    parser.add_argument(
        "--secure",
        action="store_true",
        help="per-robot logins and a router ACL: each agent reaches only its own keys",
    )
    parser.add_argument("--quiet", action="store_true", help="no progress line")
    add_wire_arguments(parser)


def main(args: argparse.Namespace) -> int:
    try:
        scenario = load_scenario(args.scenario)
        lidar = {}
        if args.lidar_model is not None:
            lidar["model"] = args.lidar_model
        if args.lidar_seed is not None:
            lidar["seed"] = args.lidar_seed
        if args.duration is not None or lidar:
            scenario = scenario.with_overrides(duration=args.duration, lidar=lidar or None)
        scenario, notes = with_controllers(scenario, variant=args.variant, sets=dict(args.set))
        for note in notes:
            print(f"note: {note}", file=sys.stderr)
    except ScenarioError as exc:
        print(f"error: {exc}", file=sys.stderr)
        return EXIT_ERROR
    if args.secure and args.connect:
        print(
            "error: --secure starts its own router with the run's ACL; drop --connect",
            file=sys.stderr,
        )
        return EXIT_ERROR
    stamp = time.strftime("%Y%m%d-%H%M%S")
    runs = Path(args.runs_dir)
    runs.mkdir(parents=True, exist_ok=True)
    base = runs / f"{scenario.name}-{stamp}"
    record = (
        None if args.no_record else Path(args.record) if args.record else base.with_suffix(".mcap")
    )
    cfg = RunConfig(
        scenario=scenario,
        realtime=args.realtime,
        record=record,
        log=base.with_suffix(".log"),
        endpoint=args.connect,
        prefix=args.prefix,
        wire=args.wire,
        namespace=args.namespace,
        progress=not args.quiet,
        timeout=args.timeout,
        view=args.view,
        view_port=args.port,
        respawn=args.respawn,
        secure=args.secure,
        view_wait=args.view and not args.no_view_wait and sys.stdin.isatty(),
    )

    def report(summary: dict) -> None:
        print(format_table(summary))
        if summary.get("record"):
            print(f"recording: {summary['record']}")
        print(f"log: {summary['log']}", flush=True)
        if args.summary:
            Path(args.summary).write_text(json.dumps(summary, indent=2))

    cfg.on_summary = report
    code, _ = run_scenario(cfg)
    return code
