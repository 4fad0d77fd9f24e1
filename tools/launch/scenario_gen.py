"""Scenario generators, and ``zencbf scenario swap --n N --radius R`` that prints one.

:func:`swap_places` is the circle swap's geometry (the suite's swap families use it
too), :func:`swap_scenario_toml` a whole swap scenario, :func:`filter_table` the
``[filter]`` table of a published parameter set.

``swap``: N robots evenly on a circle of radius R (m), each driving to the
antipode; ``--perturb P`` moves each start by up to P metres at random
(``--seed``) to break the symmetry. The output is validated before it is
printed; exit status 2 (with the reason on stderr) when it would be invalid,
e.g. robots overlapping at the start.
"""

from __future__ import annotations

import argparse
import math
import sys
from collections.abc import Mapping
from pathlib import Path
from typing import Any

import numpy as np

from agents.params import FilterParams
from schemas.robot import ROBOT_RADIUS
from schemas.scenario import ScenarioError, parse_scenario
from schemas.scenario.writer import toml_float, toml_value

#: The ``[filter]`` keys a generated scenario sets (the rest are the defaults).
FILTER_KEYS = ("variant", "speed_limit", "k_abs", "gp_length_scale", "offset", "h_c0")


def filter_table(preset: str, variant: str = "ce-cbf") -> dict[str, Any]:
    """The ``[filter]`` table of parameter set ``preset`` ("moving" or "static";
    :meth:`agents.params.FilterParams.preset`, docs/algorithm.md section 9)."""
    params = FilterParams.preset(preset, variant=variant).to_dict()
    # gp_length_scale 0 ("the variant's default") is left out: a scene run with another
    # variant (``--variant``, the suite) then gets that variant's own ell
    return {k: params[k] for k in FILTER_KEYS if not (k == "gp_length_scale" and not params[k])}


def swap_places(n: int, radius: float) -> list[tuple[float, float, float, tuple[float, float]]]:
    """The circle swap's geometry: per robot ``(x, y, heading, goal)`` (m, m, rad, m).

    Robot ``k`` sits at angle ``pi/2 + 2 pi k / n`` on the circle, facing the centre;
    its goal is the antipode. Coordinates are rounded to 1e-12 m (cos(pi/2) reads 0.0).
    """
    out = []
    for k in range(n):
        angle = math.pi / 2 + 2 * math.pi * k / n
        x, y = _clean(radius * math.cos(angle)), _clean(radius * math.sin(angle))
        heading = math.atan2(0.0 - y, 0.0 - x)  # 0.0 - y: no -0.0, so pi not -pi
        out.append((x, y, heading, (_clean(-x), _clean(-y))))
    return out


def swap_scenario_toml(
    n: int,
    radius: float,
    perturb: float = 0.0,
    seed: int = 0,
    *,
    name: str | None = None,
    duration: float | None = None,
    filter: Mapping[str, Any] | None = None,
) -> str:
    """TOML of ``n`` robots on a circle of ``radius`` (m), each going to the antipode.

    Robot ``k`` (named ``tb<k>``) sits at angle ``pi/2 + 2 pi k / n``, facing the
    centre; its goal is the antipode of its *unperturbed* start. ``perturb`` (m)
    moves each start by a random vector of length at most ``perturb`` (uniform
    in the disc, from ``numpy.random.default_rng(seed)``), which breaks the
    symmetry of the swap. ``n = 4, radius = 0.75`` is the paper's four-robot swap.

    ``duration`` defaults to the time to cross at 0.2 m/s, times 3, at least
    20 s, rounded up to 5 s. ``filter`` defaults to ``filter_table("moving")``.

    Raises:
        ScenarioError: the robots would overlap at the start (too small a
            radius for ``n``, or too large a perturbation), or bad arguments.
    """
    errors = []
    if not isinstance(n, int) or n < 1:
        errors.append(f"n: expected a whole number >= 1, got {n!r}")
    if not (isinstance(radius, int | float) and math.isfinite(radius) and radius > 0):
        errors.append(f"radius: expected a number > 0, got {radius!r}")
    if not (isinstance(perturb, int | float) and math.isfinite(perturb) and perturb >= 0):
        errors.append(f"perturb: expected a number >= 0, got {perturb!r}")
    if errors:
        raise ScenarioError(errors, source="swap generator")
    if n > 1:
        spacing = 2 * radius * math.sin(math.pi / n)
        needed = 2 * ROBOT_RADIUS + 2 * perturb
        if spacing < needed:
            least = needed / (2 * math.sin(math.pi / n))
            raise ScenarioError(
                [
                    f"radius: {n} robots on a circle of {radius:g} m are {spacing:.3f} m apart, "
                    f"need {needed:.3f} m (with perturb {perturb:g}); use --radius >= {least:.3f}"
                ],
                source="swap generator",
            )
    rng = np.random.default_rng(seed)
    if duration is None:
        duration = 5.0 * math.ceil(max(20.0, 3 * 2 * radius / 0.2) / 5.0)
    description = f"{n} robots on a circle of radius {radius:g} m swap to the antipodes"
    if perturb:
        description += f" (starts perturbed by up to {perturb:g} m, seed {seed})"
    lines = [
        f"name = {toml_value(name or f'swap{n}')}",
        f"description = {toml_value(description)}",
        f"duration = {toml_float(duration)}",
        "dt = 0.02",
        "",
        "[filter]",
        *(f"{k} = {toml_value(v)}" for k, v in (filter or filter_table("moving")).items()),
        "",
    ]
    for k, (x, y, heading, goal) in enumerate(swap_places(n, radius)):
        dx = dy = 0.0
        if perturb:
            rho = perturb * math.sqrt(rng.uniform())
            phi = rng.uniform(0.0, 2 * math.pi)
            dx, dy = rho * math.cos(phi), rho * math.sin(phi)
        start = [_clean(x + dx), _clean(y + dy), heading]
        lines += [
            "[[robots]]",
            f'name = "tb{k}"',
            f"start = {toml_value(start)}",
            f"goal = {toml_value(list(goal))}",
            "",
        ]
    text = "\n".join(lines)
    parse_scenario(text, source="swap generator")  # validate before handing out
    return text


def _clean(x: float) -> float:
    """Round to 1e-12 m so that e.g. cos(pi/2) prints as 0.0, not 6e-17."""
    return round(x, 12) + 0.0


def add_arguments(parser: argparse.ArgumentParser) -> None:
    sub = parser.add_subparsers(title="generators", metavar="KIND", dest="kind")
    swap = sub.add_parser("swap", help="N robots on a circle swap to the antipodes")
    swap.add_argument("--n", type=int, required=True, help="number of robots")
    swap.add_argument("--radius", type=float, required=True, help="circle radius (m)")
    swap.add_argument("--perturb", type=float, default=0.0, help="max start displacement (m)")
    swap.add_argument("--seed", type=int, default=0, help="seed of the perturbation")
    swap.add_argument("--duration", type=float, help="simulated seconds (default: from radius)")
    swap.add_argument("--name", help="scenario name (default: swap<N>)")
    swap.add_argument("-o", "--output", help="write to this file instead of stdout")


def main(args: argparse.Namespace) -> int:
    if args.kind != "swap":
        print(
            "usage: zencbf scenario swap --n N --radius R [--perturb P] [--seed S]", file=sys.stderr
        )
        return 2
    try:
        text = swap_scenario_toml(
            args.n,
            args.radius,
            args.perturb,
            args.seed,
            name=args.name,
            duration=args.duration,
        )
    except ScenarioError as exc:
        print(exc, file=sys.stderr)
        return 2
    if args.output:
        Path(args.output).write_text(text + "\n", encoding="utf-8")
    else:
        print(text)
    return 0
