"""`zencbf plot` on a real nonconvex run: the robot goes round the trap and reaches its goal."""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from tools.log.plot import FIGURES, plot_run
from tools.log.runlog import load_run

pytestmark = pytest.mark.stack


@pytest.fixture(scope="module")
def nonconvex(tmp_path_factory) -> Path:
    tmp = tmp_path_factory.mktemp("nonconvex")
    log = tmp / "nonconvex.mcap"
    cmd = [sys.executable, "-m", "tools.cli", "run", "nonconvex", "--quiet", "--record", str(log)]
    done = subprocess.run(
        cmd + ["--runs-dir", str(tmp)], capture_output=True, text=True, timeout=180
    )
    assert done.returncode == 0, done.stdout + done.stderr
    return log


def test_the_trajectory_leaves_the_cup_goes_round_it_and_ends_at_the_goal(nonconvex):
    run = load_run(nonconvex)
    tb0 = run.robots["tb0"]
    x, y = tb0.pose[:, 1], tb0.pose[:, 2]
    assert y.min() < -1.0 or y.max() > 1.0  # passed beside the cup (it spans y in [-1, 1])
    assert x[-1] > 0.1  # ended beyond the cup's far wall
    assert np.hypot(x[-1] - tb0.goal[0], y[-1] - tb0.goal[1]) < 0.15


def test_the_circulation_is_held_while_going_round(nonconvex):
    tb0 = load_run(nonconvex).robots["tb0"]
    t, k_cir, held = tb0.filter[:, 0], tb0.filter[:, 1], tb0.filter[:, 2] > 0.5
    assert held.any() and not held[-1]
    assert np.all(k_cir[held] > 0.99)  # a hold starts above 1 - eps_c and then pins k_cir to 1
    assert t[held][-1] - t[held][0] > 10.0


def test_the_closest_return_stays_above_the_robot_radius(nonconvex):
    run = load_run(nonconvex)
    assert run.robots["tb0"].scan[:, 1].min() > run.robot_radius


def test_plot_writes_every_figure_of_the_nonconvex_run(nonconvex, tmp_path):
    assert sorted(p.name for p in plot_run(load_run(nonconvex), tmp_path)) == sorted(FIGURES)
