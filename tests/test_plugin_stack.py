"""A controller written outside the repository runs in every agent process, beside the
built-ins in the suite, with no file of zencbf changed: the worked example of
docs/examples/scan_cbf.py, copied to a folder of its own and put on PYTHONPATH."""

from __future__ import annotations

import json
import shutil
import subprocess
import sys
from pathlib import Path

import pytest

from tests.stack import assert_report_matches, run_summary, zencbf

pytestmark = pytest.mark.stack

EXAMPLE = Path(__file__).resolve().parent.parent / "docs" / "examples" / "scan_cbf.py"
NAME = "scan_cbf:ScanCbf"


@pytest.fixture(scope="module")
def plugin_env(tmp_path_factory) -> dict[str, str]:
    where = tmp_path_factory.mktemp("theirs")
    shutil.copy(EXAMPLE, where / "scan_cbf.py")
    return {"PYTHONPATH": str(where)}


def test_a_plugin_drives_every_robot_and_the_report_agrees(tmp_path, plugin_env):
    ours, theirs = assert_report_matches(
        tmp_path, "headon2", "--variant", NAME, "--set", "margin=0.12", env=plugin_env
    )
    assert theirs["variant"] == NAME and ours["variant"] == NAME
    assert [r["variant"] for r in theirs["robots"]] == [NAME, NAME]
    assert theirs["controller_faults"] == 0 and theirs["contacts"] == 0
    # it reports no mode: none is counted (not zero switches)
    assert theirs["smoothness"]["mode_switches_per_min"] is None
    assert ours["smoothness"]["mode_switches_per_min"] is None


def test_a_plugin_parameter_it_does_not_take_is_refused_before_anything_starts(
    tmp_path, plugin_env
):
    proc = zencbf(
        "run", "headon2", "--variant", NAME, "--set", "marg=1", "--runs-dir", str(tmp_path),
        env=plugin_env,
    )  # fmt: skip
    assert proc.returncode == 2
    assert f"controller '{NAME}'" in proc.stderr and "'marg'" in proc.stderr
    assert "accepted: alpha, gain, lookahead, margin, sectors, speed" in proc.stderr
    assert not list(tmp_path.glob("*.mcap"))  # nothing was started


def test_a_raising_controller_is_counted_and_the_run_goes_on(tmp_path):
    code, summary = run_summary(
        tmp_path, "headon2", "--variant", "tests.plugins.faulty:RaisesEvery", "--set", "every=25"
    )
    assert code in (0, 1)  # ran to its end: the [expect] may fail, nothing crashed
    for r in summary["robots"]:
        assert r["controller_faults"] >= 1, r
    log = next(tmp_path.glob("*.log"), None)
    assert summary["controller_faults"] == sum(r["controller_faults"] for r in summary["robots"])
    del log


@pytest.mark.parametrize("mode", ["--in-process", None])
def test_the_suite_runs_a_plugin_beside_the_default(tmp_path, plugin_env, mode):
    out = tmp_path / "suite.json"
    args = ["--variants", f"ce-cbf,{NAME}", "--families", "swap-2:1", "--json", str(out)]
    proc = subprocess.run(
        [sys.executable, "-m", "tools.suite.suite", *args, *([mode] if mode else [])],
        capture_output=True,
        text=True,
        timeout=600,
        stdin=subprocess.DEVNULL,
        env={**__import__("os").environ, **plugin_env},
    )
    doc = json.loads(out.read_text())
    assert [row["variant"] for row in doc["rows"]] == ["ce-cbf", NAME], proc.stderr[-2000:]
    assert f"| {NAME} | swap-2 |" in proc.stdout
