"""``zencbf suite``: the deadlock benchmark suite, through the real distributed stack
or in process.

Runs every (variant, family, seed) of the plan as one ``zencbf run`` (router, world,
one agent process per robot; lockstep clock), or with ``--in-process`` as one
:func:`tools.launch.local.run_local` (same physics, LiDAR and controllers, no Zenoh, several
times faster). A variant is any controller name (:mod:`agents.registry`): a built-in,
``module.path:ClassName`` or an entry point. Reports per variant and family: success
rate, contacts, minimum clearance, mean time to goal of the robots that reached it,
slowdown (|u| / |u_nom| while driving to the goal), and how the robots that did not
arrive failed (:mod:`world.outcome`, the world's own summary fields): *deadlock*
(standing still: less than 5 cm of net motion in the last 5 s) or *livelock* (still
moving and circulating when the time budget ended).

Output: a markdown table (``--md``), JSON with every run's summary (``--json``), and
a progress bar on stderr (runs done / total, ETA). Families: see
:mod:`tools.suite.families` and docs/suite.md. ``--quick`` is the CI slice
(``swap-8`` x 3 seeds, one random trap, the paper's trap; ``ce-cbf`` only).

Exit status: 0 when every run of the required variants (``--require``, default:
all that ran) succeeded, 1 when one did not, 2 on bad arguments, 130 on Ctrl-C
(the files then hold the runs done so far).
"""

from __future__ import annotations

import argparse
import contextlib
import json
import os
import platform
import statistics
import subprocess
import sys
import threading
import time
from collections.abc import Callable, Iterable, Mapping, Sequence
from dataclasses import asdict, dataclass
from pathlib import Path
from typing import Any, TextIO

from agents.registry import add_set_argument, builtin_names
from schemas.actuator import ACTUATOR_MODELS
from schemas.scenario import ScenarioError
from schemas.wire import DEFAULT_WIRE, WIRES
from tools.suite.families import FAMILIES, FamilyError, family
from world.outcome import STILL_FOR, STILL_SPEED, Smoothness, smoothness

#: Variants run by default, the default first.
DEFAULT_VARIANTS: tuple[str, ...] = builtin_names()
#: The CI slice: family -> seeds (0 .. n-1).
QUICK_PLAN = "swap-8:3,trap-random:1,nonconvex-paper:1"


# ---------------------------------------------------------------------------
# The plan
# ---------------------------------------------------------------------------


@dataclass(frozen=True)
class RunSpec:
    """One run of the suite: a filter variant on scenario ``seed`` of ``family``."""

    variant: str
    family: str
    seed: int

    @property
    def label(self) -> str:
        return f"{self.variant} {self.family} s{self.seed}"


Seeds = int | range


def seed_list(seeds: Seeds) -> range:
    """The seeds of a plan entry: ``K`` is 0..K-1, a range is itself."""
    return range(seeds) if isinstance(seeds, int) else seeds


def parse_families(text: str, *, default_seeds: int) -> list[tuple[str, Seeds]]:
    """``"swap-8:3,doorway,swap-16:1-4"`` -> ``[("swap-8", 3), ("doorway", default_seeds),
    ("swap-16", range(1, 5))]``.

    ``all`` is every family, ``swap`` every circle swap; ``NAME:K`` runs seeds 0..K-1,
    ``NAME:A-B`` seeds A..B.

    Raises:
        FamilyError: an unknown family or a bad seed count.
    """
    out: dict[str, Seeds] = {}
    for item in (p.strip() for p in text.split(",")):
        if not item:
            continue
        name, _, count = item.partition(":")
        first, dash, last = count.partition("-")
        try:
            if dash:
                seeds: Seeds = range(int(first), int(last) + 1)
            else:
                seeds = int(count) if count else default_seeds
        except ValueError:
            raise FamilyError(
                f"{item!r}: seeds must be a whole number (NAME:SEEDS) or a range (NAME:FIRST-LAST)"
            ) from None
        if (len(seeds) if dash else seeds) < 1 or (dash and int(first) < 0):
            raise FamilyError(f"{item!r}: seed count must be >= 1 (and seeds >= 0)")
        if name == "all":
            names = list(FAMILIES)
        elif name == "swap":
            names = [n for n in FAMILIES if n.startswith("swap-")]
        else:
            names = [family(name).name]
        for n in names:
            out[n] = seeds
    if not out:
        raise FamilyError("no families given; e.g. --families swap-8,doorway (or 'all')")
    return list(out.items())


def plan_runs(variants: Sequence[str], families: Sequence[tuple[str, Seeds]]) -> list[RunSpec]:
    """Every run, variant-major: for each variant, each family, its seeds (:func:`seed_list`)."""
    return [
        RunSpec(v, name, seed)
        for v in variants
        for name, seeds in families
        for seed in seed_list(seeds)
    ]


# ---------------------------------------------------------------------------
# Metrics (pure functions of a run's summary; the outcome is world.outcome's)
# ---------------------------------------------------------------------------


def robot_outcome(robot: dict) -> dict:
    """One robot's suite metrics: its summary entry's outcome fields
    (:func:`world.outcome.robot_summary`)."""
    return {
        "name": robot.get("name"),
        "reached": bool(robot.get("reached")),
        "t_reach": robot.get("t_reach"),
        "slowdown": robot.get("slowdown"),
        "deadlock_at": robot.get("deadlock_at"),
        "moved_last_s": robot.get("moved_last_s"),
        "failure": robot.get("failure"),
        "deadlock": bool(robot.get("deadlock")),
        "livelock": bool(robot.get("livelock")),
        "controller_faults": int(robot.get("controller_faults", 0)),
    }


def run_metrics(summary: dict | None, outcomes: Sequence[dict]) -> dict:
    """The run-level numbers the table aggregates (``summary`` None: the run failed)."""
    if summary is None:
        return {"ran": False, "success": False}
    robots = summary.get("robots", [])
    return {
        "ran": True,
        "success": bool(summary.get("success")),
        "contacts": int(summary.get("contacts", 0)),
        "min_clearance": min((r["min_clearance"] for r in robots), default=None),
        "t_goal": [r["t_reach"] for r in robots if r.get("reached")],
        "slowdown": [o["slowdown"] for o in outcomes if o.get("slowdown") is not None],
        "deadlocks": sum(1 for o in outcomes if o.get("deadlock")),
        "livelocks": sum(1 for o in outcomes if o.get("livelock")),
        "controller_faults": sum(o.get("controller_faults", 0) for o in outcomes),
        "sim_s": summary.get("sim_s"),
        "makespan": summary.get("all_reached_at"),
        "smoothness": summary.get("smoothness"),
    }


def aggregate(results: Sequence[dict]) -> list[dict]:
    """One row per (variant, family), in the order they first appear in ``results``."""
    groups: dict[tuple[str, str], list[dict]] = {}
    for r in results:
        groups.setdefault((r["variant"], r["family"]), []).append(r)
    rows = []
    for (variant, fam), runs in groups.items():
        m = [r["metrics"] for r in runs]
        ran = [x for x in m if x["ran"]]
        t_goal = [t for x in ran for t in x["t_goal"]]
        slow = [s for x in ran for s in x["slowdown"]]
        clearances = [x["min_clearance"] for x in ran if x["min_clearance"] is not None]
        makespans = [x["makespan"] for x in ran if x.get("makespan") is not None]
        rows.append(
            {
                "variant": variant,
                "family": fam,
                "runs": len(runs),
                "errors": len(runs) - len(ran),
                "successes": sum(1 for x in m if x["success"]),
                "success_pct": 100.0 * sum(1 for x in m if x["success"]) / len(runs),
                "contacts": sum(x["contacts"] for x in ran),
                "min_clearance": min(clearances) if clearances else None,
                "mean_t_goal": sum(t_goal) / len(t_goal) if t_goal else None,
                "slowdown": sum(slow) / len(slow) if slow else None,
                "median_makespan": _median(makespans),
                "deadlocks": sum(x["deadlocks"] for x in ran),
                "livelocks": sum(x["livelocks"] for x in ran),
                "controller_faults": sum(x.get("controller_faults", 0) for x in ran),
                "smoothness": smoothness(
                    [Smoothness.from_figures(x["smoothness"]) for x in ran if x.get("smoothness")]
                ),
                "wall_s": sum(r["wall_s"] for r in runs),
            }
        )
    return rows


def _median(xs: Sequence[float]) -> float | None:
    return statistics.median(xs) if xs else None


def makespans(results: Sequence[dict]) -> dict[tuple[str, str], dict[int, float | None]]:
    """(variant, family) -> seed -> makespan (s; None: not every robot reached its goal)."""
    out: dict[tuple[str, str], dict[int, float | None]] = {}
    for r in results:
        m = r["metrics"]
        out.setdefault((r["variant"], r["family"]), {})[r["seed"]] = (
            m.get("makespan") if m.get("ran") else None
        )
    return out


# ---------------------------------------------------------------------------
# The ORCA baseline (an oracle: tools/suite/orca.py)
# ---------------------------------------------------------------------------

#: What the baseline table says of ORCA.
ORACLE_NOTE = (
    "ORCA is an oracle, not a competitor on equal terms: every robot knows the exact "
    "position and velocity of its neighbours and the exact map, and drives holonomically "
    "(tools/suite/orca.py: pyrvo, |v| <= 0.2 m/s, time horizon 5 s)"
)


def run_baseline(
    families: Sequence[tuple[str, Seeds]], *, actuator: str | None = None
) -> list[dict]:
    """ORCA (:func:`tools.suite.orca.run_orca`) on every (family, seed) of the plan.

    ``actuator`` is ignored by ORCA (it drives holonomically) but recorded.

    Raises:
        tools.suite.orca.BaselineError: pyrvo is missing.
    """
    from tools.suite.orca import run_orca

    out = []
    for name, seeds in families:
        for seed in seed_list(seeds):
            result = run_orca(family(name).generate(seed))
            out.append({"family": name, "seed": seed, "actuator": actuator, **result})
    return out


def baseline_table(results: Sequence[dict], baseline: Sequence[dict]) -> str:
    """Per family: ORCA's success and median makespan, each variant's median makespan
    and its ratio to ORCA's over the seeds both finished (every robot at its goal)."""
    ours = makespans(results)
    variants = list(dict.fromkeys(r["variant"] for r in results))
    families = list(dict.fromkeys(b["family"] for b in baseline))
    head = "| family | ORCA success | ORCA contacts | ORCA median makespan (s) |"
    for v in variants:
        head += f" {v} median makespan (s) | {v} / ORCA |"
    lines = [head, "|---|" + "---:|" * (3 + 2 * len(variants))]
    for f in families:
        runs = [b for b in baseline if b["family"] == f]
        orca = {b["seed"]: b["makespan"] for b in runs}
        ok = sum(1 for b in runs if b["success"])
        cells = [
            f"{ok}/{len(runs)}",
            str(sum(b["contacts"] for b in runs)),
            _num(_median([m for m in orca.values() if m is not None]), ".1f"),
        ]
        for v in variants:
            mine = ours.get((v, f), {})
            both = [s for s in mine if mine[s] is not None and orca.get(s) is not None]
            mm = _median([m for m in mine.values() if m is not None])
            ratio = (
                _median([mine[s] for s in both]) / _median([orca[s] for s in both])
                if both
                else None
            )
            cells += [_num(mm, ".1f"), _num(ratio, ".2f") + (f" ({len(both)})" if both else "")]
        lines.append(f"| {f} | " + " | ".join(cells) + " |")
    return "\n".join(lines)


# ---------------------------------------------------------------------------
# Output
# ---------------------------------------------------------------------------


def _num(x: float | None, fmt: str) -> str:
    return "-" if x is None else format(x, fmt)


def markdown_table(rows: Sequence[dict]) -> str:
    """The suite's table: one line per (variant, family)."""
    head = (
        "| variant | family | runs | success | contacts | min clearance (m) | mean t_goal (s) "
        "| slowdown | deadlocks | livelocks | hold sw/min | mode sw/min | mean abs dv (m/s²) "
        "| mean abs dω (rad/s²) | RMS jerk (m/s³) | wall (s) |"
    )
    lines = [head, "|---|---|" + "---:|" * 14]
    for r in rows:
        errors = f" ({r['errors']} failed to run)" if r["errors"] else ""
        faults = f" ({r['controller_faults']} controller faults)" if r["controller_faults"] else ""
        sm = r.get("smoothness") or {}
        lines.append(
            f"| {r['variant']} | {r['family']} | {r['runs']}{errors} | {r['success_pct']:.0f} % "
            f"| {r['contacts']} | {_num(r['min_clearance'], '.3f')} "
            f"| {_num(r['mean_t_goal'], '.1f')} | {_num(r['slowdown'], '.2f')} "
            f"| {r['deadlocks']} | {r['livelocks']}{faults} "
            f"| {_num(sm.get('hold_switches_per_min'), '.1f')} "
            f"| {_num(sm.get('mode_switches_per_min'), '.1f')} | {_num(sm.get('dv_per_s'), '.2f')} "
            f"| {_num(sm.get('domega_per_s'), '.1f')} | {_num(sm.get('jerk_rms'), '.0f')} "
            f"| {r['wall_s']:.0f} |"
        )
    return "\n".join(lines)


def overview_table(rows: Sequence[dict]) -> str:
    """Success % (contacts) with families as lines and variants as columns; a cell
    whose runs did not all start (a refused scenario or parameter) says how many."""
    variants = list(dict.fromkeys(r["variant"] for r in rows))
    families = list(dict.fromkeys(r["family"] for r in rows))
    cell = {(r["variant"], r["family"]): r for r in rows}
    lines = [
        "| family | " + " | ".join(variants) + " |",
        "|---|" + "---:|" * len(variants),
    ]
    for f in families:
        cells = []
        for v in variants:
            r = cell.get((v, f))
            if r is None:
                cells.append("")
                continue
            text = f"{r['success_pct']:.0f} % ({r['contacts']})"
            if r["errors"]:  # a run that never started is not a run the filter failed
                text += f", {r['errors']} of {r['runs']} did not run"
            cells.append(text)
        lines.append(f"| {f} | " + " | ".join(cells) + " |")
    return "\n".join(lines)


def machine(root: Path | None = None) -> dict:
    """Where the suite ran: CPU model, cores, OS, Python, git commit, and the
    uncommitted Python files under agents/, world/ and schemas/ (they change results).

    ``root``: the checkout whose commit and changes are read (default: the one this
    module is in)."""
    cpu = platform.processor() or ""
    with contextlib.suppress(OSError):
        for line in Path("/proc/cpuinfo").read_text().splitlines():
            if line.startswith("model name"):
                cpu = line.split(":", 1)[1].strip()
                break
    commit, dirty = None, []
    with contextlib.suppress(OSError, subprocess.SubprocessError):
        # the checkout's root: git reads the pathspecs below relative to it (from tools/
        # they named nothing, and every run said "no uncommitted files")
        here = root or Path(__file__).resolve().parents[2]
        commit = subprocess.run(
            ["git", "rev-parse", "--short", "HEAD"], cwd=here, capture_output=True, text=True
        ).stdout.strip()
        status = subprocess.run(
            ["git", "status", "--porcelain", "--", "agents", "world", "schemas"],
            cwd=here,
            capture_output=True,
            text=True,
        ).stdout
        dirty = [line[3:] for line in status.splitlines() if line[3:].endswith(".py")]
    return {
        "cpu": cpu,
        "cores": os.cpu_count(),
        "os": f"{platform.system()} {platform.release()}",
        "python": platform.python_version(),
        "commit": commit or None,
        "uncommitted": dirty,
    }


def markdown_report(
    rows: Sequence[dict],
    meta: dict,
    *,
    results: Sequence[dict] = (),
    baseline: Sequence[dict] | None = None,
) -> str:
    """The whole markdown file: how it was made, the overview and the full table."""
    m = meta.get("machine", {})
    lines = [
        "# zencbf suite",
        "",
        f"`{meta.get('command', 'zencbf suite')}` at {meta.get('started', '?')}, "
        f"commit {m.get('commit') or '?'}"
        + (f" + uncommitted {', '.join(m['uncommitted'])}" if m.get("uncommitted") else "")
        + f"; {m.get('cpu') or 'unknown CPU'}, "
        f"{m.get('cores', '?')} cores, {m.get('os', '')}, Python {m.get('python', '')}; "
        f"{meta.get('runs_done', 0)}/{meta.get('runs_total', 0)} runs in "
        f"{meta.get('wall_s', 0.0):.0f} s wall" + (" (partial)" if meta.get("partial") else ""),
        "",
        "Success % (contacts):",
        "",
        overview_table(rows),
        "",
        markdown_table(rows),
        "",
        "success: every robot at its goal and no contact; min clearance over all runs; "
        "mean t_goal over robots that reached their goal; slowdown: sum |u| / sum |u_nom| "
        "before the goal, mean over robots; deadlocks / livelocks: robots not at their goal "
        f"standing still (moved < {STILL_SPEED * STILL_FOR * 100:g} cm in "
        f"{STILL_FOR:g} s) / still moving and circulating at the end (world/outcome.py); "
        "hold sw/min, mode sw/min: switches of the filter records' hold flag, and of their "
        "policy mode (controllers that report no mode: -), per robot-minute; mean abs dv, "
        "dω: mean change of the applied command between ticks, per second of driving; "
        "RMS jerk of the commanded speed; all pooled over the robots' ticks before their "
        "goal (world/outcome.py); see docs/suite.md.",
        "",
    ]
    if baseline:
        lines += [
            "## Baseline: ORCA (oracle)",
            "",
            baseline_table(results, baseline),
            "",
            ORACLE_NOTE + ". Makespan: the time the last robot reached its goal, median "
            "over the seeds where every robot did; the ratio is of the medians over the "
            "seeds both finished (their number in brackets).",
            "",
        ]
    return "\n".join(lines)


def write_outputs(
    results: Sequence[dict],
    meta: dict,
    *,
    json_path: Path | None,
    md_path: Path | None,
    baseline: Sequence[dict] | None = None,
) -> list[dict]:
    """Aggregate ``results`` and write the JSON and markdown files given; return the rows."""
    rows = aggregate(results)
    if json_path is not None:
        doc = {"meta": meta, "rows": rows, "runs": list(results)}
        if baseline is not None:
            doc["baseline"] = list(baseline)
        tmp = json_path.with_name(json_path.name + ".tmp")
        tmp.write_text(json.dumps(doc, indent=1))
        tmp.replace(json_path)
    if md_path is not None:
        md_path.write_text(markdown_report(rows, meta, results=results, baseline=baseline))
    return rows


class ProgressBar:
    """``[=====>     ] 5/24 runs  1m20s  ETA 3m05s  ce-cbf swap-8 s2`` on a stream.

    The ETA weighs the runs left by their expected cost (robots x simulated
    seconds, plus start-up), scaled by how the runs done so far compared with
    their expected cost. On a terminal the line redraws every second; otherwise
    one line per finished run.
    """

    def __init__(self, costs: Sequence[float], stream: TextIO = sys.stderr) -> None:
        self.costs = list(costs)
        self.stream = stream
        self.tty = bool(getattr(stream, "isatty", lambda: False)())
        self.done = 0
        self.done_cost = 0.0
        self.t0 = time.monotonic()
        self.current = ""
        self._lock = threading.Lock()
        self._stop = threading.Event()
        self._thread: threading.Thread | None = None

    def eta(self) -> float | None:
        """Seconds left, or None before the first run finished."""
        if self.done_cost <= 0:
            return None
        elapsed = time.monotonic() - self.t0
        left = sum(self.costs[self.done :]) if self.done < len(self.costs) else 0.0
        return elapsed / self.done_cost * left

    def line(self, width: int = 24) -> str:
        total = len(self.costs)
        filled = int(width * self.done / total) if total else width
        bar = "=" * filled + (">" if filled < width else "") + " " * (width - filled - 1)
        eta = self.eta()
        text = f"[{bar[:width]}] {self.done}/{total} runs  {_clock(time.monotonic() - self.t0)}"
        text += f"  ETA {_clock(eta)}" if eta is not None else "  ETA ?"
        return text + (f"  {self.current}" if self.current else "")

    def start(self) -> None:
        if self.tty:
            self._thread = threading.Thread(target=self._tick, daemon=True)
            self._thread.start()

    def _tick(self) -> None:
        while not self._stop.wait(1.0):
            self._draw()

    def _draw(self) -> None:
        with self._lock:
            if self.tty:
                print("\r\033[K" + self.line(), end="", file=self.stream, flush=True)

    def began(self, label: str) -> None:
        self.current = label
        self._draw()

    def finished(self, index: int, note: str) -> None:
        with self._lock:
            self.done += 1
            self.done_cost += self.costs[index]
            if self.tty:
                print("\r\033[K" + note, file=self.stream, flush=True)
            else:
                print(f"{note}   {self.line()}", file=self.stream, flush=True)
        self._draw()

    def stop(self) -> None:
        self._stop.set()
        if self._thread is not None:
            self._thread.join(timeout=2.0)
        if self.tty:
            print("\r\033[K" + self.line(), file=self.stream, flush=True)


def _clock(seconds: float | None) -> str:
    if seconds is None:
        return "?"
    s = int(round(seconds))
    return f"{s // 3600}h{s % 3600 // 60:02d}m" if s >= 3600 else f"{s // 60}m{s % 60:02d}s"


# ---------------------------------------------------------------------------
# Running
# ---------------------------------------------------------------------------


def expected_cost(n_robots: int, duration: float) -> float:
    """Rough wall seconds of a run: 2 s start-up + 0.05 s per robot and simulated second."""
    return 2.0 + 0.05 * n_robots * duration


def execute(
    spec: RunSpec,
    *,
    in_process: bool = False,
    sets: Mapping[str, Any] | None = None,
    wire: str = DEFAULT_WIRE,
    actuator: str | None = None,
) -> dict:
    """Run ``spec``, through the real stack or in process; return its result record
    (JSON-ready).

    ``sets``: controller parameters for every robot (``--set``); ``wire``: ``"bridge"``
    or ``"ros2"`` through the stack (:mod:`schemas.wire`; in process there is no wire);
    ``actuator``: the actuator model of every robot (:data:`schemas.actuator.ACTUATOR_MODELS`;
    None: the scenario's own, ideal in every family).
    """
    from tools.launch.controllers import with_controllers

    t0 = time.monotonic()
    scenario = family(spec.family).generate(spec.seed)
    try:
        if actuator is not None:
            scenario = scenario.with_overrides(actuator={"model": actuator})
        scenario, _ = with_controllers(scenario, variant=spec.variant, sets=sets)
    except ScenarioError as exc:
        print(f"error: {spec.label}: {exc}", file=sys.stderr)
        code, summary = 2, None
    else:
        if in_process:
            from tools.launch.local import run_local

            summary = run_local(scenario)
            code = 0 if summary["expect_ok"] else 1
        else:
            from tools.launch.run import RunConfig, run_scenario

            code, summary = run_scenario(
                RunConfig(scenario=scenario, progress=False, record=None, prefix="suite", wire=wire)
            )
    robots = summary.get("robots", []) if summary else []
    outcomes = [robot_outcome(r) for r in robots]
    return {
        **asdict(spec),
        "scenario": scenario.name,
        "robots_n": len(scenario.robots),
        "duration": scenario.duration,
        "exit_code": code,
        "wall_s": time.monotonic() - t0,
        "metrics": run_metrics(summary, outcomes),
        "robots": outcomes,
        "summary": summary,
    }


def _note(spec: RunSpec, result: dict) -> str:
    m = result["metrics"]
    if not m["ran"]:
        return f"{spec.label}: ERROR (exit {result['exit_code']})"
    state = "ok" if m["success"] else "FAILED"
    extra = []
    if not m["success"]:
        reached = len(m["t_goal"])
        extra.append(f"{reached}/{result['robots_n']} at goal")
        if m["contacts"]:
            extra.append(f"{m['contacts']} contacts")
        if m["deadlocks"]:
            extra.append(f"{m['deadlocks']} deadlocked")
        if m["livelocks"]:
            extra.append(f"{m['livelocks']} livelocked")
    detail = f" ({', '.join(extra)})" if extra else ""
    return f"{spec.label}: {state}{detail}, sim {m['sim_s']:.1f} s in {result['wall_s']:.1f} s"


def run_suite(
    specs: Sequence[RunSpec],
    *,
    jobs: int = 1,
    in_process: bool = False,
    sets: Mapping[str, Any] | None = None,
    wire: str = DEFAULT_WIRE,
    actuator: str | None = None,
    on_result: Callable[[int, dict], None] | None = None,
    progress: ProgressBar | None = None,
) -> tuple[list[dict], bool]:
    """Run ``specs`` (``jobs`` at a time); return (results in plan order, interrupted)."""
    results: dict[int, dict] = {}
    interrupted = False

    def done(i: int, result: dict) -> None:
        results[i] = result
        if progress is not None:
            progress.finished(i, _note(specs[i], result))
        if on_result is not None:
            on_result(i, result)

    if jobs <= 1:
        try:
            for i, spec in enumerate(specs):
                if progress is not None:
                    progress.began(spec.label)
                result = execute(
                    spec, in_process=in_process, sets=sets, wire=wire, actuator=actuator
                )
                if result["exit_code"] == 130:
                    interrupted = True
                    break
                done(i, result)
        except KeyboardInterrupt:
            interrupted = True
    else:
        import concurrent.futures as cf
        import multiprocessing

        ctx = multiprocessing.get_context("spawn")
        with cf.ProcessPoolExecutor(max_workers=jobs, mp_context=ctx) as pool:
            futures = {
                pool.submit(
                    execute, s, in_process=in_process, sets=sets, wire=wire, actuator=actuator
                ): i
                for i, s in enumerate(specs)
            }
            try:
                for fut in cf.as_completed(futures):
                    result = fut.result()
                    if result["exit_code"] == 130:
                        interrupted = True
                        break
                    done(futures[fut], result)
            except KeyboardInterrupt:
                interrupted = True
            if interrupted:
                pool.shutdown(wait=True, cancel_futures=True)
    return [results[i] for i in sorted(results)], interrupted


# ---------------------------------------------------------------------------
# Command line
# ---------------------------------------------------------------------------


def _csv(text: str) -> list[str]:
    return [p.strip() for p in text.split(",") if p.strip()]


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument(
        "--variants",
        default=",".join(DEFAULT_VARIANTS),
        help=f"filter variants, comma-separated (default {','.join(DEFAULT_VARIANTS)})",
    )
    parser.add_argument(
        "--families",
        default="all",
        help="families, comma-separated; NAME:K runs seeds 0..K-1; 'swap' = every swap, "
        f"'all' (default) = {', '.join(FAMILIES)}",
    )
    parser.add_argument("--seeds", type=int, default=3, help="seeds per family (default 3)")
    parser.add_argument(
        "--quick",
        action="store_true",
        help=f"the CI slice: --families {QUICK_PLAN} --variants ce-cbf (unless given)",
    )
    parser.add_argument("--json", metavar="FILE", help="write every run and the table as JSON")
    parser.add_argument("--md", metavar="FILE", help="write the markdown report")
    parser.add_argument(
        "--jobs", type=int, default=1, help="runs at once (default 1; each run is many processes)"
    )
    parser.add_argument(
        "--require",
        metavar="V,...",
        help="exit 1 only when a run of these variants fails (default: every variant run)",
    )
    parser.add_argument(
        "--in-process",
        action="store_true",
        help="run each scene in this process (tools/launch/local.py: same physics, LiDAR and "
        "controllers, no Zenoh) instead of through the stack",
    )
    parser.add_argument(
        "--actuator",
        metavar="MODEL",
        help="actuator model of every robot of every scene (world/actuator.py: "
        f"{', '.join(ACTUATOR_MODELS)}); default: the scene's own (ideal)",
    )
    add_set_argument(parser, scope="every robot of every variant")
    parser.add_argument(
        "--wire", choices=WIRES, default=DEFAULT_WIRE, help="see `zencbf run --help`"
    )
    parser.add_argument(
        "--baseline",
        choices=("orca",),
        help="also run ORCA on every scene (an oracle: exact neighbour states, holonomic; "
        "needs pyrvo) and add its success and makespan columns",
    )
    parser.add_argument("--list", action="store_true", help="print the plan and exit")


def main(args: argparse.Namespace) -> int:
    """``zencbf suite`` (see the module docstring).

    Long on purpose: the argument checks, the plan, the runs and the outputs, in the order the
    command does them."""
    from agents.controller import ControllerError
    from agents.registry import resolve

    variants_given = args.variants != ",".join(DEFAULT_VARIANTS)
    variants = _csv(args.variants) if (variants_given or not args.quick) else ["ce-cbf"]
    if not variants:
        print("error: no variants given, e.g. --variants ce-cbf,my_mod:Mine", file=sys.stderr)
        return 2
    try:
        for v in variants:
            resolve(v)
    except ControllerError as exc:
        print(f"error: --variants: {exc}", file=sys.stderr)
        return 2
    if args.actuator is not None and args.actuator not in ACTUATOR_MODELS:
        print(
            f"error: --actuator: unknown model {args.actuator!r}; "
            f"expected one of: {', '.join(ACTUATOR_MODELS)}",
            file=sys.stderr,
        )
        return 2
    if args.seeds < 1 or args.jobs < 1:
        print("error: --seeds and --jobs must be >= 1", file=sys.stderr)
        return 2
    plan_text = QUICK_PLAN if args.quick and args.families == "all" else args.families
    try:
        families = parse_families(plan_text, default_seeds=args.seeds)
        specs = plan_runs(variants, families)
        scenarios = {(s.family, s.seed): family(s.family).generate(s.seed) for s in specs}
    except FamilyError as exc:
        print(f"error: {exc}", file=sys.stderr)
        return 2
    required = set(_csv(args.require)) if args.require else set(variants)
    if args.list:
        for s in specs:
            sc = scenarios[(s.family, s.seed)]
            print(f"{s.label}: {sc.name}, {len(sc.robots)} robots, {sc.duration:g} s")
        return 0
    costs = [
        expected_cost(len(sc.robots), sc.duration)
        for sc in (scenarios[(s.family, s.seed)] for s in specs)
    ]
    json_path = Path(args.json) if args.json else None
    md_path = Path(args.md) if args.md else None
    meta: dict[str, Any] = {
        "command": "zencbf suite " + " ".join(_argv_of(args)),
        "started": time.strftime("%Y-%m-%dT%H:%M:%S%z"),
        "machine": machine(),
        "wire": "in-process" if args.in_process else args.wire,
        "variants": variants,
        "families": {n: list(seed_list(k)) for n, k in families},
        "actuator": args.actuator or "scene's own (ideal)",
        "runs_total": len(specs),
        "runs_done": 0,
        "partial": True,
        "wall_s": 0.0,
    }
    t0 = time.monotonic()
    collected: list[dict] = []
    baseline = None
    if args.baseline == "orca":
        from tools.suite.orca import BaselineError

        try:
            baseline = run_baseline(families, actuator=args.actuator)
        except BaselineError as exc:
            print(f"error: --baseline orca: {exc}", file=sys.stderr)
            return 2
        ok = sum(1 for b in baseline if b["success"])
        print(f"ORCA baseline: {ok}/{len(baseline)} scenes succeeded", file=sys.stderr)

    def on_result(_i: int, result: dict) -> None:
        collected.append(result)
        meta.update(runs_done=len(collected), wall_s=time.monotonic() - t0)
        write_outputs(collected, meta, json_path=json_path, md_path=md_path, baseline=baseline)

    bar = ProgressBar(costs)
    bar.start()
    try:
        results, interrupted = run_suite(
            specs,
            jobs=args.jobs,
            in_process=args.in_process,
            sets=dict(args.set),
            wire=args.wire,
            actuator=args.actuator,
            on_result=on_result,
            progress=bar,
        )
    finally:
        bar.stop()
    meta.update(partial=interrupted, runs_done=len(results), wall_s=time.monotonic() - t0)
    rows = write_outputs(results, meta, json_path=json_path, md_path=md_path, baseline=baseline)
    print(markdown_table(rows))
    if baseline:
        print()
        print(baseline_table(results, baseline))
        print(ORACLE_NOTE)
    if interrupted:
        print(f"interrupted after {len(results)}/{len(specs)} runs", file=sys.stderr)
        return 130
    failed = [r for r in results if r["variant"] in required and not r["metrics"]["success"]]
    for r in failed:
        what = "failed" if r["metrics"]["ran"] else "did not run (see its error above)"
        print(f"{what}: {r['variant']} {r['family']} seed {r['seed']}", file=sys.stderr)
    return 1 if failed else 0


def _argv_of(args: argparse.Namespace) -> Iterable[str]:
    """The options as given (for the report's header)."""
    return sys.argv[2:] if len(sys.argv) > 1 and sys.argv[1] == "suite" else sys.argv[1:]


if __name__ == "__main__":
    _parser = argparse.ArgumentParser(prog="zencbf suite", description=__doc__)
    add_arguments(_parser)
    sys.exit(main(_parser.parse_args()))
