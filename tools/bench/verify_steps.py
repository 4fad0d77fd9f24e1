"""Replay a reference step-vector file through the filter, open loop, and report agreement.

Each robot gets its own SafetyFilter; the recorded pose, ranges and goal of every
step are fed in order, and the filter's SI input u, k_cir and hold flag are compared
with the recorded ones on every step where the published filter had data
(``n_data > 0``). Exit status 0 iff p99 |du| <= 1e-5 and hold never differs, 1 if
not, 2 if the file cannot be read.
"""

from __future__ import annotations

import argparse
import json
import math
import sys
import zipfile
from dataclasses import asdict, dataclass
from pathlib import Path
from typing import Any

import numpy as np

from agents.filter import SafetyFilter
from agents.params import VARIANTS, FilterParams, ParamError

#: Pass thresholds (m/s) of the comparison.
P99_DU_LIMIT = 1e-5

#: reference params key -> FilterParams name
_KEYS = {
    "speed_limit": "speed_limit",
    "k_abs": "k_abs",
    "gp_length_scale": "gp_length_scale",
    "gp_sigma_f": "gp_sigma_f",
    "gp_sigma_y": "gp_sigma_y",
    "dh_dt": "offset",
    "h_c_0": "h_c0",
    "a_c": "a",
    "psi_1_rad": "psi_1",
    "hold_release_margin": "hold_release",
    "hold_start_threshold": "hold_threshold",
    "min_d_sample": "min_sample_distance",
    "robot_rad_in_h": "robot_radius",
    "lookahead_l": "lookahead",
    "Pgain": "p_gain",
}

_ARRAYS = ("pos", "theta", "ranges", "u", "k_cir", "hold", "n_data", "params")


class StepFileError(Exception):
    """The step-vector file is missing or not in the format of reference/README.md."""


@dataclass(frozen=True)
class StepFile:
    """A loaded step-vector file (T steps, R robots); arrays as in reference/README.md."""

    arrays: dict[str, np.ndarray]
    meta: dict[str, Any]
    params: FilterParams
    goals: np.ndarray  # (R, 2)
    max_range: float

    @property
    def steps(self) -> int:
        return int(self.arrays["pos"].shape[0])

    @property
    def robots(self) -> int:
        return int(self.arrays["pos"].shape[1])


def params_from_reference(meta: dict[str, Any], *, variant: str = "ce-cbf-paper") -> FilterParams:
    """FilterParams of a reference file's ``params`` JSON (checks inf_norm_bound and b)."""
    values = {ours: meta[theirs] for theirs, ours in _KEYS.items() if theirs in meta}
    missing = sorted(set(_KEYS) - set(meta))
    if missing:
        raise StepFileError(f"params JSON lacks {', '.join(missing)}")
    values["variant"] = variant
    try:
        p = FilterParams.from_mapping(values)
    except ParamError as exc:
        raise StepFileError(f"params JSON has an impossible value: {exc}") from exc
    for key, ours in (("inf_norm_bound", p.inf_norm_bound), ("b", p.b), ("u_m", p.speed_limit)):
        if key in meta and not math.isclose(float(meta[key]), ours, rel_tol=1e-9):
            raise StepFileError(f"params JSON {key}={meta[key]} disagrees with derived {ours}")
    return p


def load_step_file(path: str | Path, *, variant: str = "ce-cbf-paper") -> StepFile:
    """Load and check a step-vector file. Raises StepFileError saying what is wrong."""
    path = Path(path)
    if not path.is_file():
        raise StepFileError(f"{path}: no such file")
    if not zipfile.is_zipfile(path):
        raise StepFileError(f"{path}: not a NumPy .npz archive (not a zip file)")
    try:
        with np.load(path, allow_pickle=False) as data:
            arrays = {k: data[k] for k in data.files}
    except (OSError, ValueError, zipfile.BadZipFile) as exc:
        raise StepFileError(f"{path}: not a NumPy .npz archive ({exc})") from exc
    missing = [k for k in _ARRAYS if k not in arrays]
    if missing:
        raise StepFileError(f"{path}: lacks array(s) {', '.join(missing)}")
    try:
        meta = json.loads(str(arrays["params"]))
    except json.JSONDecodeError as exc:
        raise StepFileError(f"{path}: params is not JSON ({exc})") from exc
    t, r = arrays["pos"].shape[:2]
    if arrays["ranges"].ndim != 3 or arrays["ranges"].shape[:2] != (t, r):
        raise StepFileError(f"{path}: ranges shape {arrays['ranges'].shape} != ({t}, {r}, rays)")
    goals = np.asarray(meta.get("goal_pos"), dtype=float).reshape(-1, 2)
    if goals.shape != (r, 2):
        raise StepFileError(f"{path}: goal_pos has {len(goals)} goals for {r} robots")
    params = params_from_reference(meta, variant=variant)
    return StepFile(arrays, meta, params, goals, float(meta.get("sense_dist", 0.5)))


@dataclass(frozen=True)
class Agreement:
    """Agreement of a replay with the recorded steps (u in m/s)."""

    file: str
    variant: str
    steps_compared: int
    max_abs_du: float
    p99_abs_du: float
    median_abs_du: float
    max_abs_dk_cir: float
    hold_mismatches: int
    infeasible_steps: int
    ok: bool


def replay(step_file: StepFile, *, variant: str | None = None) -> dict[str, np.ndarray]:
    """Every robot's filter over the file: u (T,R,2), k_cir (T,R), hold (T,R), infeasible."""
    params = step_file.params
    if variant is not None:
        params = FilterParams.from_mapping({"variant": variant}, base=params)
    a = step_file.arrays
    t_n, r_n = step_file.steps, step_file.robots
    rays = a["ranges"].shape[2]
    u = np.zeros((t_n, r_n, 2))
    k_cir = np.zeros((t_n, r_n))
    hold = np.zeros((t_n, r_n), dtype=bool)
    infeasible = np.zeros((t_n, r_n), dtype=bool)
    pos, theta, ranges = a["pos"], a["theta"], a["ranges"]
    for r in range(r_n):
        f = SafetyFilter(params, rays=rays, max_range=step_file.max_range)
        goal = tuple(step_file.goals[r])
        for t in range(t_n):
            rec = f.step_si(ranges[t, r], (pos[t, r, 0], pos[t, r, 1], theta[t, r]), goal)
            u[t, r] = rec.u
            k_cir[t, r] = rec.k_cir
            hold[t, r] = rec.hold
            infeasible[t, r] = rec.status == "infeasible_kept_previous"
    return {"u": u, "k_cir": k_cir, "hold": hold, "infeasible": infeasible}


def compare(step_file: StepFile, *, variant: str = "ce-cbf-paper", name: str = "") -> Agreement:
    """Replay and compare on the steps with n_data > 0."""
    out = replay(step_file, variant=variant)
    a = step_file.arrays
    mask = a["n_data"] > 0
    du = np.abs(out["u"] - a["u"]).max(axis=-1)[mask]
    dk = np.abs(out["k_cir"] - a["k_cir"])[mask]
    hold_mis = int(np.count_nonzero(out["hold"][mask] != a["hold"][mask]))
    n = int(mask.sum())
    p99 = float(np.percentile(du, 99)) if n else 0.0
    return Agreement(
        file=name,
        variant=variant,
        steps_compared=n,
        max_abs_du=float(du.max()) if n else 0.0,
        p99_abs_du=p99,
        median_abs_du=float(np.median(du)) if n else 0.0,
        max_abs_dk_cir=float(dk.max()) if n else 0.0,
        hold_mismatches=hold_mis,
        infeasible_steps=int(out["infeasible"].sum()),
        ok=bool(n > 0 and p99 <= P99_DU_LIMIT and hold_mis == 0),
    )


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument(
        "file", help="step-vector archive (.npz), e.g. ../shared/reference/swap4_steps.npz"
    )
    parser.add_argument("--variant", default="ce-cbf-paper", choices=VARIANTS)
    parser.add_argument("--json", action="store_true", help="print one JSON object")


def main(args: argparse.Namespace) -> int:
    try:
        sf = load_step_file(args.file, variant=args.variant)
    except StepFileError as exc:
        print(f"verify-steps: {exc}", file=sys.stderr)
        return 2
    res = compare(sf, variant=args.variant, name=str(args.file))
    if args.json:
        print(json.dumps(asdict(res)))
    else:
        print(f"{res.file}: {sf.steps} steps x {sf.robots} robot(s), variant {res.variant}")
        print(f"  compared {res.steps_compared} steps with data")
        print(
            f"  |du| max {res.max_abs_du:.3g}  p99 {res.p99_abs_du:.3g}  "
            f"median {res.median_abs_du:.3g} m/s   |dk_cir| max {res.max_abs_dk_cir:.3g}"
        )
        print(f"  hold mismatches {res.hold_mismatches}, infeasible steps {res.infeasible_steps}")
        print(f"  {'OK' if res.ok else 'FAIL'} (p99 |du| <= {P99_DU_LIMIT:g}, no hold mismatch)")
    return 0 if res.ok else 1
