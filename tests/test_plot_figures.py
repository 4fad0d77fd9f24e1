"""`zencbf plot` turns a recorded run into the paper-style figures."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
from mcap.writer import Writer
from test_record_support import client, publish, recorded, running_router, settle

from tools.bench.record import synthetic_run
from tools.cli import main as cli
from tools.log.plot import FIGURES, plot_run
from tools.log.recorder import Recorder
from tools.log.runlog import load_run

STEPS = 40


@pytest.fixture(scope="module")
def log(tmp_path_factory) -> Path:
    """A synthetic two-robot run, recorded by the Recorder through a real router."""
    path = tmp_path_factory.mktemp("plot") / "run.mcap"
    with running_router() as endpoint, client(endpoint) as sub, client(endpoint) as pub:
        with Recorder(path, session=sub) as rec:
            settle(pub)
            recorded(rec, publish(pub, synthetic_run(robots=2, steps=STEPS)))
    return path


def test_load_run_collects_each_robots_series_in_time_order(log):
    run = load_run(log)
    assert sorted(run.robots) == ["tb0", "tb1"]
    tb1 = run.robots["tb1"]
    assert tb1.pose.shape == (STEPS, 4) and tb1.scan.shape == (STEPS, 2)
    assert tb1.filter.shape == (STEPS, 8)
    # each record's mode and event, in the rows' order (the synthetic run: hold <=> "hold")
    assert tb1.mode.shape == tb1.event.shape == (STEPS,)
    assert list(tb1.mode) == ["hold" if h else "free" for h in tb1.filter[:, 2]]
    assert set(tb1.filter[:, 7]) == {1.0} and set(tb1.event) == {""}
    assert np.all(np.diff(tb1.pose[:, 0]) > 0)
    assert tb1.pose[0, 1:3] == pytest.approx([-1.2, 0.2])
    assert tb1.goal == pytest.approx((1.2, 0.2))


def test_load_run_takes_radius_from_the_map_and_speed_limit_from_the_scenario(log):
    run = load_run(log)
    assert run.robot_radius == pytest.approx(0.1)
    assert run.speed_limit == pytest.approx(0.2 * np.sqrt(2))


def test_closest_return_is_the_minimum_of_each_scan(log):
    tb0 = load_run(log).robots["tb0"]
    rays = np.arange(360) * np.pi / 180
    s = 0.0  # first step
    expected = np.min(np.minimum(0.5, 0.25 + 0.2 * np.abs(np.sin(rays + s * 3)) + 0.1 * s))
    assert tb0.scan[0, 1] == pytest.approx(expected, abs=1e-6)


def test_plot_writes_the_four_figures_as_png(log, tmp_path):
    paths = plot_run(load_run(log), tmp_path / "figs")
    assert sorted(p.name for p in paths) == sorted(FIGURES)
    for p in paths:
        assert p.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"


def test_plot_command_prints_the_files_it_wrote(log, tmp_path, capsys):
    assert cli(["plot", str(log), "-o", str(tmp_path / "out")]) == 0
    out = capsys.readouterr().out
    assert all(name in out for name in FIGURES)


def test_plot_of_a_foreign_mcap_is_an_error_saying_it_holds_no_zencbf_messages(tmp_path, capsys):
    path = tmp_path / "foreign.mcap"
    with open(path, "wb") as f:
        writer = Writer(f)
        writer.start()
        channel = writer.register_channel("/things", "json", 0)
        writer.add_message(channel, 1, b"{}", 1)
        writer.finish()
    assert cli(["plot", str(path), "-o", str(tmp_path / "out")]) == 1
    assert "no zencbf messages" in capsys.readouterr().err


def test_plot_of_an_empty_file_is_an_error_saying_it_is_empty(tmp_path, capsys):
    path = tmp_path / "empty.mcap"
    path.write_bytes(b"")
    assert cli(["plot", str(path), "-o", str(tmp_path / "out")]) == 1
    assert "empty" in capsys.readouterr().err
