"""Encode/decode wall time of the wire messages (``zencbf bench codec``).

Times a 360-ray LaserScan and a FilterRecord with 100 kept points (the sizes a
run sends every step), best of several batches, in microseconds per message.
Target: <= 30 us for each encode and decode of the scan.
"""

from __future__ import annotations

import argparse
import json
import time
from collections.abc import Callable

import numpy as np

from schemas.codec import decode, encode
from schemas.helpers import header, scan_msg
from schemas.messages import FilterRecord

TARGET_US = 30.0


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("--json", action="store_true", help="print one JSON object")
    parser.add_argument("--number", type=int, default=2000, help="messages per batch")
    parser.add_argument("--repeat", type=int, default=7, help="batches; the best is reported")


def _best_us(fn: Callable[[], object], number: int, repeat: int) -> float:
    best = float("inf")
    for _ in range(repeat):
        t0 = time.perf_counter()
        for _ in range(number):
            fn()
        best = min(best, time.perf_counter() - t0)
    return best / number * 1e6


def sample_messages() -> dict[str, object]:
    """The benchmarked messages: name -> message."""
    rng = np.random.default_rng(0)
    scan = scan_msg(
        12.34,
        "robot_0",
        rng.uniform(0.05, 0.5, 360),
        angle_min=0.0,
        angle_increment=np.deg2rad(1.0),
        range_min=0.05,
        range_max=0.5,
        scan_time=0.02,
    )
    record = FilterRecord(
        header=header(12.34, "robot_0"),
        seq=617,
        variant="ce-cbf",
        h=0.31,
        grad_h=np.array([0.2, -0.9]),
        k_cir=0.4,
        k_sts=0.5,
        hold=True,
        u_nom=np.array([0.1, 0.0]),
        u=np.array([0.05, 0.07]),
        v=0.08,
        omega=0.9,
        n_points=100,
        points=rng.uniform(-2, 2, 200).astype(np.float32),
        status="solved",
        reason="",
        solve_time_us=85.0,
        mode="hold",
        sense=1,
        event="",
    )
    return {"scan_360": scan, "filter_record_100": record}


def run(number: int, repeat: int) -> dict[str, dict[str, float]]:
    """name -> {"bytes", "encode_us", "decode_us"}."""
    out = {}
    for name, msg in sample_messages().items():
        data = encode(msg)
        cls = type(msg)
        out[name] = {
            "bytes": len(data),
            "encode_us": round(_best_us(lambda m=msg: encode(m), number, repeat), 3),
            "decode_us": round(_best_us(lambda c=cls, d=data: decode(c, d), number, repeat), 3),
        }
    return out


def main(args: argparse.Namespace) -> int:
    results = run(args.number, args.repeat)
    scan = results["scan_360"]
    ok = scan["encode_us"] <= TARGET_US and scan["decode_us"] <= TARGET_US
    if args.json:
        print(json.dumps({"bench": "codec", "target_us": TARGET_US, "ok": ok, "results": results}))
    else:
        for name, r in results.items():
            print(
                f"{name:20s} {r['bytes']:6d} B  encode {r['encode_us']:7.2f} us"
                f"  decode {r['decode_us']:7.2f} us"
            )
        print(f"target: scan encode and decode <= {TARGET_US} us each: {'ok' if ok else 'MISSED'}")
    return 0 if ok else 1
