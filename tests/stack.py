"""Helpers for tests that run the real distributed stack (``zencbf run`` as a subprocess)."""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path


def zencbf(*args: str, timeout: float = 240.0) -> subprocess.CompletedProcess:
    """Run ``zencbf ARGS`` with this interpreter; capture its output."""
    return subprocess.run(
        [sys.executable, "-m", "tools.cli", *args],
        capture_output=True,
        text=True,
        timeout=timeout,
        stdin=subprocess.DEVNULL,
    )


def run_summary(tmp_path: Path, scenario: str, *args: str) -> tuple[int, dict]:
    """``zencbf run SCENARIO ARGS --summary ...``; return (exit code, summary)."""
    summary = tmp_path / "summary.json"
    proc = zencbf(
        "run",
        scenario,
        "--quiet",
        "--no-record",
        "--runs-dir",
        str(tmp_path),
        "--summary",
        str(summary),
        *args,
    )
    assert summary.exists(), f"no summary; exit {proc.returncode}\n{proc.stdout}\n{proc.stderr}"
    return proc.returncode, json.loads(summary.read_text())
