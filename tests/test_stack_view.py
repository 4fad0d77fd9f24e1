"""``zencbf run --view``: the viewer serves during the run and, on a terminal, after it."""

from __future__ import annotations

import os
import pty
import select
import signal
import sys
import time

import pytest

from tests.stack import processes_mentioning
from tools.launch.run import free_port

pytestmark = pytest.mark.stack


def test_viewer_stays_after_the_run_until_ctrl_c(tmp_path):
    port = str(free_port())
    pid, fd = pty.fork()
    if pid == 0:  # the child: zencbf run on a terminal, where Ctrl-C interrupts
        # (a test runner started in the background ignores SIGINT, and its children
        # inherit that: the run would never see the Ctrl-C below)
        signal.signal(signal.SIGINT, signal.SIG_DFL)
        os.execv(
            sys.executable,
            [
                sys.executable,
                "-m",
                "tools.cli",
                "run",
                "headon2",
                "--view",
                "--port",
                port,
                "--no-record",
                "--quiet",
                "--runs-dir",
                str(tmp_path),
            ],
        )
    out, deadline, interrupted = b"", time.monotonic() + 120, False
    try:
        while time.monotonic() < deadline:
            ready, _, _ = select.select([fd], [], [], 0.2)
            if ready:
                try:
                    chunk = os.read(fd, 4096)
                except OSError:
                    break
                if not chunk:
                    break
                out += chunk
            if not interrupted and b"Ctrl-C to stop it" in out:
                time.sleep(0.5)
                assert processes_mentioning(f"--port {port}"), "no viewer after the run"
                os.kill(pid, signal.SIGINT)
                interrupted = True
    finally:
        # a failure above, or a run that never asks for Ctrl-C, must not leave the child
        # running and this test waiting for it
        for sig in (signal.SIGINT, signal.SIGKILL):
            done, status = os.waitpid(pid, os.WNOHANG)
            deadline = time.monotonic() + 10
            while not done and time.monotonic() < deadline:
                time.sleep(0.1)
                done, status = os.waitpid(pid, os.WNOHANG)
            if done:
                break
            os.kill(pid, sig)
        else:
            _, status = os.waitpid(pid, 0)
    text = out.decode(errors="replace")
    assert interrupted, text
    assert "headon2: success" in text
    assert f"viewer: http://127.0.0.1:{port}" in text or f"127.0.0.1:{port}" in text
    assert os.waitstatus_to_exitcode(status) == 0
    time.sleep(0.5)
    assert processes_mentioning(f"--port {port}") == []
