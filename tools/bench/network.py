"""``zencbf bench network``: real-time swap4 across two network namespaces, swept over delay
and loss, to find where it breaks.

Router and world run in one namespace, the four agents in another (:mod:`tools.net.netlab`);
the link between them gets a one-way delay with jitter (+- a third of it) through
:mod:`tools.net.delay_relay`, or nftables packet loss. For every condition it records success
(every robot at its goal, no contact), when the last robot reached its goal (simulated s),
and the scan-to-command latency (ms, p50 and p99: from the world publishing a scan to
receiving the command that answers it). It writes ``network.md`` (the table, the machine,
the commit and the command) and ``figures/network.png`` into ``--out`` (default ``docs``),
and prints the breaking point: the first delay and the first loss of the sweep at which a
robot touches another or does not reach its goal within ``--duration``.

Needs root, ``ip`` and ``nft``. Each condition is one run of 10-70 s.
"""

from __future__ import annotations

import argparse
import json
import sys
import tempfile
import time
from pathlib import Path

from tools.net import netlab

DEFAULT_DELAYS_MS = (0, 25, 50, 100, 150, 200, 300, 400)
DEFAULT_LOSSES_PCT = (0, 5, 10, 20, 30, 40)


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument(
        "--delays", default=",".join(map(str, DEFAULT_DELAYS_MS)), help="one-way delays, ms"
    )
    parser.add_argument(
        "--losses", default=",".join(map(str, DEFAULT_LOSSES_PCT)), help="packet losses, %%"
    )
    parser.add_argument("--duration", type=float, default=60.0, help="simulated s per run (60)")
    parser.add_argument("--out", default="docs", help="where network.md and figures/ go (docs)")
    parser.add_argument("--json", action="store_true", help="also print the rows as JSON")


def _numbers(text: str) -> list[float]:
    try:
        return [float(x) for x in text.split(",") if x.strip()]
    except ValueError:
        raise SystemExit(f"error: expected comma-separated numbers, got {text!r}") from None


def row(kind: str, value: float, s: dict) -> dict:
    """One table row of a run's summary: ``kind`` "delay" (ms) or "loss" (%)."""
    lat = s["scan_to_command"]
    return {
        "kind": kind,
        "value": value,
        "reached": sum(r["reached"] for r in s["robots"]),
        "robots": len(s["robots"]),
        "contacts": s["contacts"],
        "success": bool(s["success"]),
        "all_reached_at": s["all_reached_at"],
        "p50_ms": lat["p50_ms"],
        "p99_ms": lat["p99_ms"],
    }


def breaking_point(rows: list[dict], kind: str) -> float | None:
    """The smallest ``kind`` value at which the run did not succeed (None: it never broke)."""
    bad = [r["value"] for r in rows if r["kind"] == kind and not r["success"]]
    return min(bad) if bad else None


def _fmt(x: float | None, spec: str) -> str:
    return "-" if x is None else format(x, spec)


def markdown(rows: list[dict], meta: dict, command: str) -> str:
    """``network.md``: how it was made, the breaking points and the table."""
    lines = [
        "# swap4 over an impaired network",
        "",
        "Real-time swap4; router and world in one network namespace, the four agents in",
        "another, joined by a veth pair. Delay: a TCP relay holding each chunk for the one-way",
        "delay +- a third of it (uniform), keeping order (the kernel has no `tc netem`). Loss:",
        "nftables `numgen random mod 100 < N drop`, both ways, in the agents' namespace.",
        "Success: every robot at its goal within the run's duration and no contact.",
        "",
        f"Made by `{command}` on {meta['cpu']} ({meta['cores']} cores, {meta['os']}, Python",
        f"{meta['python']}) at commit {meta['commit']}, {meta['date']}.",
        "",
    ]
    for kind, unit in (("delay", "ms one-way"), ("loss", "% packet loss")):
        bp = breaking_point(rows, kind)
        lines.append(
            f"- **{kind}**: "
            + (f"first fails at {bp:g} {unit}" if bp is not None else "never failed in the sweep")
        )
    lines += [
        "",
        "![success, time to goal and latency against delay and loss](figures/network.png)",
        "",
        "| condition | reached | contacts | all reached at (sim s) "
        "| scan-to-command p50 / p99 (ms) |",
        "|---|---:|---:|---:|---:|",
    ]
    for r in rows:
        cond = f"{r['value']:g} ms delay" if r["kind"] == "delay" else f"{r['value']:g} % loss"
        lines.append(
            f"| {cond} | {r['reached']}/{r['robots']} | {r['contacts']} | "
            f"{_fmt(r['all_reached_at'], '.2f')} | "
            f"{_fmt(r['p50_ms'], '.1f')} / {_fmt(r['p99_ms'], '.1f')} |"
        )
    return "\n".join(lines) + "\n"


def figure(rows: list[dict], path: Path) -> None:
    """Success, time to goal and p50 latency against delay (top) and loss (bottom)."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, axes = plt.subplots(2, 3, figsize=(12, 6.5), constrained_layout=True)
    for ax_row, (kind, label) in zip(
        axes, (("delay", "one-way delay (ms)"), ("loss", "packet loss (%)")), strict=True
    ):
        rs = [r for r in rows if r["kind"] == kind]
        x = [r["value"] for r in rs]
        ax_row[0].plot(x, [r["reached"] for r in rs], "o-", label="reached")
        ax_row[0].plot(x, [r["contacts"] for r in rs], "s--", label="contacts")
        ax_row[0].set_ylabel("robots / contacts")
        ax_row[0].legend()
        ax_row[1].plot(x, [r["all_reached_at"] or float("nan") for r in rs], "o-")
        ax_row[1].set_ylabel("all reached at (sim s)")
        ax_row[2].plot(x, [r["p50_ms"] or float("nan") for r in rs], "o-", label="p50")
        ax_row[2].plot(x, [r["p99_ms"] or float("nan") for r in rs], "s--", label="p99")
        ax_row[2].set_ylabel("scan-to-command (ms)")
        ax_row[2].legend()
        for ax in ax_row:
            ax.set_xlabel(label)
            ax.grid(alpha=0.3)
    path.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(path, dpi=90)
    plt.close(fig)


def main(args: argparse.Namespace) -> int:
    why = netlab.unavailable()
    if why is not None:
        print(f"error: {why}", file=sys.stderr)
        return 2
    from tools.suite.suite import machine

    delays, losses = _numbers(args.delays), _numbers(args.losses)
    rows: list[dict] = []
    with netlab.lab() as the, tempfile.TemporaryDirectory(prefix="zencbf-net-") as tmp:
        plan = [("delay", d, netlab.Condition(delay_s=d / 1e3, jitter_s=d / 3e3)) for d in delays]
        plan += [("loss", p, netlab.Condition(loss_pct=p)) for p in losses]
        for i, (kind, value, cond) in enumerate(plan):
            t0 = time.monotonic()
            try:
                s = netlab.run_swap4(the, cond, Path(tmp) / f"run{i}", duration=args.duration)
            except RuntimeError as exc:
                print(f"{cond.label()}: {exc}", file=sys.stderr)
                continue
            r = row(kind, value, s)
            rows.append(r)
            print(
                f"{cond.label():>24}: reached {r['reached']}/{r['robots']}, contacts "
                f"{r['contacts']}, all at {_fmt(r['all_reached_at'], '.2f')} s, p50 "
                f"{_fmt(r['p50_ms'], '.1f')} ms ({time.monotonic() - t0:.0f} s wall)",
                flush=True,
            )
    meta = {**machine(), "date": time.strftime("%Y-%m-%d")}
    defaults = {
        "delays": ",".join(map(str, DEFAULT_DELAYS_MS)),
        "losses": ",".join(map(str, DEFAULT_LOSSES_PCT)),
        "duration": 60.0,
    }
    given = {"delays": args.delays, "losses": args.losses, "duration": args.duration}
    command = "zencbf bench network" + "".join(
        f" --{k} {v}" for k, v in given.items() if v != defaults[k]
    )
    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    (out / "network.md").write_text(markdown(rows, meta, command))
    figure(rows, out / "figures" / "network.png")
    for kind, unit in (("delay", "ms"), ("loss", "%")):
        bp = breaking_point(rows, kind)
        print(
            f"breaking point, {kind}: " + ("none in the sweep" if bp is None else f"{bp:g} {unit}")
        )
    print(f"wrote {out / 'network.md'} and {out / 'figures' / 'network.png'}")
    if args.json:
        print(json.dumps(rows))
    return 0
