"""Where a filter's |d omega| comes from: a closed-loop run, each step's turn-rate change
attributed to one cause (docs/filter-history.md, "Issue 13: where |d omega| comes from").

In process (:func:`tools.launch.local.run_local`), every robot's step recorded through
``on_step``; the sum of |omega_k - omega_{k-1}| over the steps before the robot reached its
goal (what :func:`world.outcome.smoothness` sums) is split by the first cause that applies
to step k or k-1, in this order:

``fallback``    the QP status is ``climb`` / ``solved_without_circulation`` /
                ``steepest_ascent`` / ``infeasible_kept_previous`` (mechanism 3)
``sense``       the circulation sense s changed (ce-cbf only)
``hold``        the hold flag changed (a hold began or ended)
``yield/push``  a standstill mode began, ran or ended (mechanism 8)
``median``      the 5-ray median (mechanism 1) changed which rays see a return
``detect``      obstacles came into or went out of LiDAR range (``no_obstacle`` on one side)
``held``        none of the above, while holding (k_cir = 1)
``free``        none of the above, not holding: the GP/QP following the scan

Run: ``.venv/bin/python -m tests.filter_smoothness SCENARIO.toml [--variant V] [--set k=v]``.
Not a test module (no ``test_`` prefix): a measuring tool kept with the closed-loop tests.
"""

from __future__ import annotations

import argparse
from collections import defaultdict
from typing import Any

import numpy as np

from agents.scan_filter import median_filter_scan
from schemas.scenario import load_scenario
from tools.launch.controllers import with_controllers
from tools.launch.local import build_controllers, run_local
from world import outcome

FALLBACKS = {
    "climb",
    "solved_without_circulation",
    "solved_past_rate_limits",
    "steepest_ascent",
    "infeasible_kept_previous",
}
CAUSES = ("fallback", "sense", "hold", "yield/push", "median", "detect", "held", "free")


def attribute(scenario_path: str, variant: str, sets: dict[str, Any]) -> dict[str, Any]:
    """Run the scene; return the summary figures and the |d omega| per cause."""
    scenario = load_scenario(scenario_path)
    scenario, _ = with_controllers(scenario, variant=variant, sets=sets or None)
    ctrls = {n: c for n, (_, c) in build_controllers(scenario).items()}
    steps: dict[str, list[dict[str, Any]]] = defaultdict(list)

    def on_step(tick: int, name: str, obs: Any, cmd: Any) -> None:
        f = ctrls[name].filter
        raw = np.asarray(obs.ranges, dtype=float)
        r = obs.robot_radius
        seen_raw = np.isfinite(raw) & (raw < obs.range_max) & (raw >= r)
        window = f.params.scan_window
        median = False
        if window > 1:
            med = median_filter_scan(raw, max_range=obs.range_max, body_radius=r, window=window)
            median = bool(((np.isfinite(med) & (med < obs.range_max)) != seen_raw).any())
        steps[name].append(
            {
                "stamp": obs.stamp,
                "omega": float(cmd.omega),
                "status": cmd.status,
                "hold": bool(cmd.hold),
                "sign": f.policy.state.sign if f.spec.policy else 1,
                "mode": cmd.mode,
                "median": median,
            }
        )

    summary = run_local(scenario, controllers=ctrls, on_step=on_step)
    per = dict.fromkeys(CAUSES, 0.0)
    count = dict.fromkeys(CAUSES, 0)
    for robot in summary["robots"]:
        reached = robot.get("t_reach")
        prev: dict[str, Any] = {"omega": 0.0, "status": "", "hold": False, "sign": 1, "mode": ""}
        prev["median"] = False
        for s in steps[robot["name"]]:
            if reached is not None and s["stamp"] >= reached:
                break
            dw = abs(s["omega"] - prev["omega"])
            pair = (prev, s)
            if any(p["status"] in FALLBACKS for p in pair):
                cause = "fallback"
            elif s["sign"] != prev["sign"]:
                cause = "sense"
            elif s["hold"] != prev["hold"]:
                cause = "hold"
            elif any(p["mode"] in ("yield", "push") for p in pair):
                cause = "yield/push"
            elif any(p["median"] for p in pair):
                cause = "median"
            elif any(p["status"] == "no_obstacle" for p in pair):
                cause = "detect"
            elif s["hold"]:
                cause = "held"
            else:
                cause = "free"
            per[cause] += dw
            count[cause] += 1
            prev = s
    smooth = outcome.pooled_smoothness(summary["robots"])
    return {"summary": summary, "smooth": smooth, "per": per, "count": count}


def table(results: dict[str, dict[str, Any]]) -> str:
    """A markdown table per variant and cause: the steps, and their part of the mean
    |d omega| per step (rad/s: the cause's sum over all steps; the parts add up to the
    mean)."""
    names = list(results)
    head = "| cause | " + " | ".join(f"{n}: steps, rad/s" for n in names)
    lines = [head + " |", "|---|" + "---:|" * len(names)]
    for c in CAUSES:
        cells = []
        for n in names:
            per, count = results[n]["per"], results[n]["count"]
            steps = sum(count.values()) or 1
            cells.append(f"{count[c]}, {per[c] / steps:.3f}")
        lines.append(f"| {c} | " + " | ".join(cells) + " |")
    cells = []
    for n in names:
        sm, summ = results[n]["smooth"], results[n]["summary"]
        cells.append(
            f"{sm['steps']} steps, {sm['domega_per_step']:.3f} rad/s per step, "
            f"{sm['hold_switches_per_min']:.1f} switches/min, makespan {summ['all_reached_at']}"
        )
    lines.append("| all | " + " | ".join(cells) + " |")
    return "\n".join(lines)


def main(argv: list[str] | None = None) -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("scenario")
    ap.add_argument("--variant", action="append", help="default: ce-cbf and ce-cbf-paper")
    ap.add_argument("--set", action="append", default=[], metavar="K=V")
    args = ap.parse_args(argv)
    sets = {}
    for kv in args.set:
        k, v = kv.split("=", 1)
        sets[k] = float(v) if any(ch in v for ch in ".e") else int(v)
    variants = args.variant or ["ce-cbf", "ce-cbf-paper"]
    results = {}
    for v in variants:
        res = attribute(args.scenario, v, sets if v == "ce-cbf" else {})
        results[v] = res
        per = res["per"]
        print(v, {k: round(x, 2) for k, x in per.items()}, "sum", round(sum(per.values()), 2))
        print("  ", {k: res["smooth"][k] for k in ("hold_switches_per_min", "domega_per_step")})
    print(table(results))


if __name__ == "__main__":
    main()
