"""``zencbf view`` as a command: the URL it prints, and the errors it gives."""

from __future__ import annotations

import signal
import socket
import subprocess
import sys
import urllib.request
from pathlib import Path

import numpy as np
import pytest

from schemas.codec import encode
from schemas.helpers import pose_msg
from schemas.messages import StaticMap
from tools.cli import main as cli
from tools.log.recorder import LogWriter


def _log(path: Path) -> Path:
    """A small log: a map and a robot's poses, under the default prefix."""
    static = StaticMap(robot_names=["r0"], robot_goals=np.array([1.0, 0.0]), robot_radius=0.1)
    with LogWriter(path) as w:
        w.write("zencbf/world/map", encode(static), log_time=1)
        for i in range(10):
            pose = pose_msg(0.1 * i, "world", 0.1 * i, 0.0, 0.0)
            w.write("zencbf/r0/pose", encode(pose), log_time=i + 2)
    return path


@pytest.mark.stack  # starts a viewer process
def test_a_busy_port_moves_the_viewer_and_the_printed_url_is_served(tmp_path):
    log = _log(tmp_path / "run.mcap")
    with socket.socket() as busy:
        busy.bind(("127.0.0.1", 0))
        busy.listen()
        taken = busy.getsockname()[1]
        proc = subprocess.Popen(
            [sys.executable, "-m", "tools.cli", "view", str(log), "--port", str(taken)],
            stdout=subprocess.PIPE,
            stderr=subprocess.DEVNULL,
            text=True,
        )
        try:
            url = None
            assert proc.stdout is not None
            for line in proc.stdout:
                if line.startswith("viewer: http://"):
                    url = line.split(" ", 1)[1].strip()
                    break
            assert url is not None and url.startswith("http://127.0.0.1:")
            assert not url.endswith(f":{taken}")
            with urllib.request.urlopen(url, timeout=10) as page:
                assert page.status == 200 and b"<html" in page.read().lower()
        finally:
            proc.send_signal(signal.SIGTERM)
            proc.wait(timeout=10)


@pytest.mark.stack  # starts a viewer process
def test_the_url_file_holds_the_url_printed(tmp_path):
    log = _log(tmp_path / "run.mcap")
    url_file = tmp_path / "url.txt"
    proc = subprocess.Popen(
        [
            sys.executable,
            "-m",
            "tools.cli",
            "view",
            str(log),
            "--port",
            "0",
            "--url-file",
            str(url_file),
        ],
        stdout=subprocess.PIPE,
        stderr=subprocess.DEVNULL,
        text=True,
    )
    try:
        assert proc.stdout is not None
        printed = next(line for line in proc.stdout if line.startswith("viewer: http://"))
        assert url_file.read_text().strip() == printed.split(" ", 1)[1].strip()
    finally:
        proc.send_signal(signal.SIGTERM)
        proc.wait(timeout=10)


def test_a_file_that_is_not_mcap_is_refused_with_the_reason(tmp_path, capsys):
    bad = tmp_path / "notes.mcap"
    bad.write_text("hello")
    assert cli(["view", str(bad)]) == 2
    assert "not an MCAP file" in capsys.readouterr().err


def test_an_mcap_without_robot_poses_is_refused(tmp_path, capsys):
    path = tmp_path / "empty.mcap"
    with LogWriter(path):
        pass
    assert cli(["view", str(path)]) == 2
    assert "no zencbf robot poses" in capsys.readouterr().err
