"""``zencbf chaos``: a bounded soak of the real stack under process faults.

One real-time circle swap of ``--robots`` robots (16) runs for ``--minutes`` (10) of wall
time (the world runs to the end, robots stay at their goals once there) on a router this
command owns, with the launcher's ``--respawn``; meanwhile it

* SIGKILLs one agent (in turn) every ``--kill-every`` s (20): the launcher starts it again;
* restarts the router every ``--router-every`` s (120): every process reconnects;
* restarts the recorder once, halfway (SIGTERM, then a new one into a second file).

At the end it prints the run's table and, per recording, whether the loss accounting
matches: for every key, the messages counted as received equal those in the file, and for
every publisher that did not restart, received + missing spans its sequence numbers. Exit
0 when every robot reached its goal with 0 contacts and every check held.

Not part of CI's default run: it takes ``--minutes`` of wall time and the machine.
"""

from __future__ import annotations

import argparse
import json
import os
import signal
import subprocess
import threading
import time
from collections import Counter
from pathlib import Path

from tools.launch.run import free_port, zencbf_command


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("--robots", type=int, default=16, help="circle swap size (16)")
    parser.add_argument("--minutes", type=float, default=10.0, help="wall minutes (10)")
    parser.add_argument("--kill-every", type=float, default=20.0, help="s between agent kills")
    parser.add_argument("--router-every", type=float, default=120.0, help="s between restarts")
    parser.add_argument("--out", default="runs", help="where the recordings and logs go (runs/)")


def _pids_with(text: str) -> list[int]:
    """Processes whose command line contains ``text`` (this one excluded)."""
    found = []
    for pid in os.listdir("/proc"):
        if not pid.isdigit() or int(pid) == os.getpid():
            continue
        try:
            cmd = Path(f"/proc/{pid}/cmdline").read_bytes().replace(b"\0", b" ").decode()
        except OSError:
            continue
        if text in cmd:
            found.append(int(pid))
    return found


def check_accounting(path: Path) -> tuple[list[str], int, int]:
    """Where the recording's loss accounting does not match its messages ([] when it does),
    the keys checked, and the keys whose publisher restarted (their span is not checked)."""
    from tools.log.mcap_read import LogReader
    from tools.log.recorder import STATS_METADATA_NAME

    reader = LogReader(path)
    written = Counter(m.topic for m in reader.messages())
    meta = reader.read_all_metadata().get(STATS_METADATA_NAME)
    if meta is None:
        return [f"{path}: no accounting record (the recorder did not close the file)"], 0, 0
    problems, topics = [], json.loads(meta["topics"])
    restarted = sum(1 for s in topics.values() if s["restarts"])
    for key, s in topics.items():
        if s["received"] != written[key]:
            problems.append(
                f"{key}: accounting says {s['received']} received, file holds {written[key]}"
            )
        if s["restarts"] == 0 and s["first_seq"] is not None and s["without_seq"] == 0:
            span = s["last_seq"] - s["first_seq"] + 1
            if s["received"] + s["missing"] != span:
                problems.append(
                    f"{key}: received {s['received']} + missing {s['missing']} != the "
                    f"{span} sequence numbers {s['first_seq']}..{s['last_seq']} sent"
                )
    return problems, len(topics), restarted


def main(args: argparse.Namespace) -> int:
    """``zencbf chaos`` (see the module docstring).

    Long on purpose: the soak is one script of timed steps (kills, restarts), written in the
    order they happen."""
    from schemas.scenario import parse_scenario
    from tools.bench.run import swap_radius
    from tools.launch.run import RunConfig, format_table, run_scenario
    from tools.launch.scenario_gen import swap_scenario_toml

    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    stamp = time.strftime("%Y%m%d-%H%M%S")
    log_path = out / f"chaos-{stamp}.log"
    log = open(log_path, "ab")  # noqa: SIM115 - closed at the end
    ep = f"tcp/127.0.0.1:{free_port()}"
    prefix = f"chaos{os.getpid()}"
    text = swap_scenario_toml(args.robots, swap_radius(args.robots), name="chaos")
    scenario = parse_scenario(text, source="chaos").with_overrides(duration=60.0 * args.minutes)

    def start(*a: str) -> subprocess.Popen:
        return subprocess.Popen(
            zencbf_command(*a), stdout=log, stderr=log, stdin=subprocess.DEVNULL
        )

    def start_recorder(path: Path) -> subprocess.Popen:
        return start("record", "-o", str(path), "--connect", ep, "--prefix", prefix, "--quiet")

    router = start("router", "--listen", ep)
    records = [out / f"chaos-{stamp}-{i}.mcap" for i in (1, 2)]
    recorder = start_recorder(records[0])
    stop = threading.Event()
    faults: Counter[str] = Counter()

    def chaos() -> None:
        nonlocal router, recorder
        t0 = time.monotonic()
        next_kill, next_router = t0 + args.kill_every, t0 + args.router_every
        halfway = t0 + 30.0 * args.minutes
        victim = 0
        while not stop.wait(0.2):
            now = time.monotonic()
            if now >= next_kill:
                next_kill += args.kill_every
                name = scenario.robots[victim % len(scenario.robots)].name
                victim += 1
                for pid in _pids_with(f"--robot {name} "):
                    if prefix in Path(f"/proc/{pid}/cmdline").read_text(errors="replace"):
                        os.kill(pid, signal.SIGKILL)
                        faults["agent killed"] += 1
            if now >= next_router:
                next_router += args.router_every
                router.kill()
                router.wait()
                router = start("router", "--listen", ep)
                faults["router restarted"] += 1
            if halfway is not None and now >= halfway:
                halfway = None
                recorder.send_signal(signal.SIGTERM)
                recorder.wait(30)
                recorder = start_recorder(records[1])
                faults["recorder restarted"] += 1

    thread = threading.Thread(target=chaos, daemon=True)
    thread.start()
    try:
        cfg = RunConfig(
            scenario=scenario,
            realtime=True,
            endpoint=ep,
            prefix=prefix,
            progress=False,
            respawn=True,
            log=log_path,
            extra_world_args=["--run-to-end"],
        )
        _, summary = run_scenario(cfg)
    finally:
        stop.set()
        thread.join(10)
        recorder.send_signal(signal.SIGTERM)
        recorder.wait(30)
        router.terminate()
        router.wait(10)
        log.close()
    print(f"faults: {dict(faults)}; log {log_path}")
    code = 0
    if summary is None:
        print("error: the run ended without a summary (see the log)")
        code = 1
    else:
        print(format_table(summary))
        if summary["contacts"] or not all(r["reached"] for r in summary["robots"]):
            code = 1
    for path in records:
        if not path.exists():
            continue
        problems, checked, restarted = check_accounting(path)
        verdict = "matches" if not problems else "DOES NOT match"
        print(
            f"{path}: accounting {verdict} ({checked} keys; {restarted} with a restarted "
            "publisher: counts checked, not their sequence span)"
        )
        for p in problems[:20]:
            print(f"  {p}")
        code = code or (1 if problems else 0)
    return code
