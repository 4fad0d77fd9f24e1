"""``zencbf secure-config`` (``tools.secure.cli``): what it writes and how it refuses."""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

import pytest

pytestmark = pytest.mark.stack  # runs `zencbf secure-config` processes


def secure_config(*args: str) -> subprocess.CompletedProcess:
    return subprocess.run(
        [sys.executable, "-m", "tools.secure.cli", *args],
        capture_output=True,
        text=True,
        timeout=60,
        stdin=subprocess.DEVNULL,
    )


def test_writes_router_and_one_config_per_role(tmp_path: Path) -> None:
    out = tmp_path / "sec"
    proc = secure_config("swap4", "--out", str(out), "--connect", "tcp/10.200.0.1:7447")
    assert proc.returncode == 0, proc.stderr
    names = {p.name for p in out.iterdir()}
    agents = {f"agent-tb{i}.json5" for i in range(4)}
    fixed = {"world.json5", "recorder.json5", "viewer.json5", "monitor.json5"}
    assert names == {"router.json5", "users.txt"} | fixed | agents
    assert str(out / "agent-tb3.json5") in proc.stdout
    world = json.loads((out / "world.json5").read_text())
    assert world["connect"]["endpoints"] == ["tcp/10.200.0.1:7447"]


def test_refuses_a_partial_tls_setup(tmp_path: Path) -> None:
    proc = secure_config("swap4", "--out", str(tmp_path / "s"), "--tls-ca", "ca.pem")
    assert proc.returncode == 2
    assert "--tls-cert" in proc.stderr


def test_refuses_an_unknown_scenario(tmp_path: Path) -> None:
    proc = secure_config("no_such_scenario", "--out", str(tmp_path / "s"))
    assert proc.returncode == 2
    assert proc.stderr.startswith("error:")
