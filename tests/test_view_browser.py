"""The viewer page in headless Chromium, on a replayed swap4 log recorded for the test.

Chromium renders viser's WebGL in software; the robot bodies are drawn unlit in their
mode or filter-state colour, so their pixels can be found in a screenshot.
"""

from __future__ import annotations

import contextlib
import io
import signal
import socket
import subprocess
import sys
import time
from collections.abc import Iterator
from pathlib import Path

import numpy as np
import pytest

from tools.viewer.browser import HeadlessPage, find_chromium
from tools.viewer.model import UNKNOWN
from tools.viewer.scene import MODE_COLORS, STATE_COLORS

pytestmark = [
    pytest.mark.stack,  # starts a viewer process and chromium
    pytest.mark.skipif(
        find_chromium() is None,
        reason="chromium is not installed (Debian: apt-get install chromium); the browser "
        "test needs it to render the page",
    ),
]

#: per-channel tolerance when looking for a state colour (edges are anti-aliased)
TOLERANCE = 18
#: a robot of radius 0.1 m covers ~2000 px in the default 1280x800 view; 4 robots
MIN_ROBOT_PIXELS = 2000
#: give up waiting for the page to settle after this long (s)
SETTLE_TIMEOUT_S = 45.0


def _cli(*args: str) -> list[str]:
    return [sys.executable, "-m", "tools.cli", *args]


def _free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return int(s.getsockname()[1])


@pytest.fixture(scope="module")
def swap4_log(tmp_path_factory: pytest.TempPathFactory) -> Path:
    """A real 6-second swap4 run through router, world, agents and recorder."""
    tmp = tmp_path_factory.mktemp("swap4")
    log = tmp / "swap4.mcap"
    proc = subprocess.run(
        _cli(
            "run",
            "swap4",
            "--record",
            str(log),
            "--quiet",
            "--duration",
            "6",
            "--runs-dir",
            str(tmp),
        ),
        capture_output=True,
        text=True,
        timeout=120,
    )
    # 1 = the scenario's expectations failed (6 s is too short to reach): still a good log
    assert proc.returncode in (0, 1), proc.stderr
    assert log.stat().st_size > 0
    return log


@contextlib.contextmanager
def viewer(log: Path, *args: str) -> Iterator[str]:
    """Run ``zencbf view LOG ARGS`` on a free port; yield the URL it prints."""
    proc = subprocess.Popen(
        _cli("view", str(log), "--port", str(_free_port()), *args),
        stdout=subprocess.PIPE,
        stderr=subprocess.STDOUT,
        text=True,
    )
    try:
        url = None
        deadline = time.monotonic() + 60
        assert proc.stdout is not None
        while url is None and time.monotonic() < deadline:
            line = proc.stdout.readline()
            if not line:
                break
            if line.startswith("viewer: http://"):
                url = line.split("viewer: ", 1)[1].strip()
        assert url is not None, f"the viewer printed no URL (status {proc.poll()})"
        yield url
    finally:
        proc.send_signal(signal.SIGTERM)
        try:
            proc.wait(timeout=10)
        except subprocess.TimeoutExpired:
            proc.kill()
            proc.wait()


def robot_mask(png: bytes) -> np.ndarray:
    """(H, W) bool: pixels within TOLERANCE of a body colour (a mode's or a filter
    state's: swap4's ce-cbf robots report modes)."""
    from PIL import Image

    rgb = np.asarray(Image.open(io.BytesIO(png)).convert("RGB"), dtype=np.int16)
    mask = np.zeros(rgb.shape[:2], dtype=bool)
    colors = [c for s, c in STATE_COLORS.items() if s != UNKNOWN]  # grey: also the grid's
    for color in (*colors, *MODE_COLORS.values()):
        mask |= np.all(np.abs(rgb - np.array(color)) <= TOLERANCE, axis=2)
    return mask


def settled_mask(page: HeadlessPage, *, timeout_s: float = SETTLE_TIMEOUT_S) -> np.ndarray:
    """The robot mask once two screenshots in a row agree and show robots (the page
    fades in and the scene streams in first); the last mask after ``timeout_s``."""
    deadline = time.monotonic() + timeout_s
    previous = None
    while True:
        mask = robot_mask(page.screenshot())
        stable = previous is not None and np.array_equal(mask, previous)
        if (stable and mask.sum() >= MIN_ROBOT_PIXELS) or time.monotonic() > deadline:
            return mask
        previous = mask
        time.sleep(0.5)


def shot_at(log: Path, t: float) -> np.ndarray:
    """The robot mask of the page opened paused at sim time ``t``."""
    with viewer(log, "--start-time", str(t), "--paused") as url, HeadlessPage(url) as page:
        return settled_mask(page)


@pytest.fixture(scope="module")
def masks(swap4_log: Path) -> dict[float, np.ndarray]:
    """Robot masks of the page at two instants of the replay."""
    return {t: shot_at(swap4_log, t) for t in (0.5, 5.5)}


def test_the_replayed_robots_are_drawn_in_their_state_colours(
    masks: dict[float, np.ndarray],
) -> None:
    assert masks[0.5].sum() >= MIN_ROBOT_PIXELS


def test_moving_the_timeline_moves_the_robots(masks: dict[float, np.ndarray]) -> None:
    early, late = masks[0.5], masks[5.5]
    assert late.sum() >= MIN_ROBOT_PIXELS
    overlap = (early & late).sum() / (early | late).sum()
    assert overlap < 0.5, f"robot pixels barely moved (overlap {overlap:.2f})"
