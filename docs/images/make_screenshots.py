"""Regenerate the viewer screenshots of docs/viewer.md (needs Debian's ``chromium``).

    python docs/images/make_screenshots.py [OUT_DIR]

Writes ``viewer-replay.png`` (a 16-robot swap replayed, paused at 14 s),
``viewer-corridor.png`` (the corridor scenario replayed, walls and rooms) and
``viewer-live.png`` (a live viewer on the router of ``zencbf run corridor --realtime``,
a few seconds into the run). Every run
is real: router, world, agents and recorder as separate processes.
"""

from __future__ import annotations

import re
import signal
import socket
import subprocess
import sys
import tempfile
import time
import urllib.request
from pathlib import Path

from tools.viewer.browser import HeadlessPage

HERE = Path(__file__).resolve().parent


def _cli(*args: str) -> list[str]:
    return [sys.executable, "-m", "tools.cli", *args]


def _free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return int(s.getsockname()[1])


def _wait_http(url: str, timeout: float = 60.0) -> None:
    deadline = time.monotonic() + timeout
    while time.monotonic() < deadline:
        try:
            with urllib.request.urlopen(url, timeout=2):
                return
        except OSError:
            time.sleep(0.2)
    raise RuntimeError(f"nothing answers on {url}")


def _shoot(url: str, out: Path, *, wait_s: float = 5.0) -> None:
    with HeadlessPage(url) as page:
        time.sleep(wait_s)
        page.dismiss_notifications()
        time.sleep(0.5)
        page.save(out)
    print(f"wrote {out}")


def _sim_time(page: HeadlessPage) -> float | None:
    """The sim time the page shows ("sim time: 6.12 s"), or None before it shows one."""
    text = page.evaluate("document.body ? document.body.innerText : ''") or ""
    m = re.search(r"sim time:\s*([0-9.]+)\s*s", text)
    return float(m.group(1)) if m else None


def live_shot(out: Path, tmp_dir: Path, *, at_s: float = 12.0, timeout_s: float = 120.0) -> None:
    """A live viewer on a router, then ``zencbf run corridor --realtime`` on that router; the
    screenshot is taken when the page shows sim time ``at_s`` (a loaded machine runs late,
    so no fixed delay would do)."""
    endpoint = f"tcp/127.0.0.1:{_free_port()}"
    port = _free_port()
    quiet = {"stdout": subprocess.DEVNULL, "stderr": subprocess.DEVNULL}
    procs = [subprocess.Popen(_cli("router", "--listen", endpoint), **quiet)]
    try:
        procs.append(
            subprocess.Popen(
                _cli("view", "--connect", endpoint, "--port", str(port), "--rate", "1"), **quiet
            )
        )
        url = f"http://127.0.0.1:{port}"
        _wait_http(url)
        with HeadlessPage(url) as page:
            deadline = time.monotonic() + timeout_s
            while _sim_time(page) is None and time.monotonic() < deadline:
                time.sleep(0.5)
            run = _cli("run", "corridor", "--realtime", "--connect", endpoint, "--no-record")
            run += ["--quiet", "--runs-dir", str(tmp_dir)]
            procs.append(subprocess.Popen(run, **quiet))
            while (_sim_time(page) or 0.0) < at_s and time.monotonic() < deadline:
                time.sleep(0.2)
            page.dismiss_notifications()
            # viser moves labels and the heat image one render late; with one update a
            # second, a second capture right after the first shows them caught up
            page.screenshot()
            page.save(out)
        print(f"wrote {out}")
    finally:
        for proc in reversed(procs):
            _stop(proc)


def _stop(proc: subprocess.Popen) -> None:
    proc.send_signal(signal.SIGINT)
    try:
        proc.wait(timeout=15)
    except subprocess.TimeoutExpired:
        proc.kill()
        proc.wait()


def replay_shot(log: Path, t: float, out: Path) -> None:
    port = _free_port()
    proc = subprocess.Popen(
        _cli("view", str(log), "--port", str(port), "--start-time", str(t), "--paused"),
        stdout=subprocess.DEVNULL,
        stderr=subprocess.DEVNULL,
    )
    try:
        url = f"http://127.0.0.1:{port}"
        _wait_http(url)
        _shoot(url, out)
    finally:
        _stop(proc)


def main(out_dir: Path) -> None:
    out_dir.mkdir(parents=True, exist_ok=True)
    with tempfile.TemporaryDirectory(prefix="zencbf-shots-") as tmp:
        tmp_dir = Path(tmp)
        toml = tmp_dir / "swap16.toml"
        toml.write_text(
            subprocess.run(
                _cli("scenario", "swap", "--n", "16", "--radius", "2.0", "--perturb", "0.05"),
                check=True,
                capture_output=True,
                text=True,
            ).stdout
        )
        for name, scenario, duration, t in (
            ("viewer-replay.png", str(toml), "30", 14.0),
            ("viewer-corridor.png", "corridor", "40", 30.0),
        ):
            log = tmp_dir / f"{Path(scenario).stem}.mcap"
            subprocess.run(
                _cli(
                    "run",
                    scenario,
                    "--record",
                    str(log),
                    "--quiet",
                    "--duration",
                    duration,
                    "--runs-dir",
                    str(tmp_dir),
                ),
                capture_output=True,
            )
            replay_shot(log, t, out_dir / name)
        live_shot(out_dir / "viewer-live.png", tmp_dir)


if __name__ == "__main__":
    main(Path(sys.argv[1]) if len(sys.argv) > 1 else HERE)
