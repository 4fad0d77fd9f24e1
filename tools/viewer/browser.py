"""Headless Chromium screenshots of the viewer page (for the browser test and the docs).

viser draws with WebGL; headless Chromium renders it in software (SwiftShader), which
is slow but exact enough for pixel checks. :func:`screenshot` waits ``budget_ms`` of
the page's virtual time, so the websocket has delivered the scene before the shot.
"""

from __future__ import annotations

import os
import shutil
import subprocess
import tempfile
from pathlib import Path

#: where Debian's ``chromium`` package puts the browser
CHROMIUM_CANDIDATES: tuple[str, ...] = ("chromium", "chromium-browser", "google-chrome")


def find_chromium() -> str | None:
    """The path of a Chromium binary on PATH, or None."""
    for name in CHROMIUM_CANDIDATES:
        found = shutil.which(name)
        if found:
            return found
    return None


def screenshot(
    url: str,
    out: str | os.PathLike[str],
    *,
    size: tuple[int, int] = (1280, 800),
    budget_ms: int = 8000,
    timeout_s: float = 90.0,
    chromium: str | None = None,
) -> Path:
    """Load ``url`` in headless Chromium and save a PNG of ``size`` (w, h) px to ``out``.

    Raises FileNotFoundError without Chromium and RuntimeError if it wrote no image.
    """
    exe = chromium or find_chromium()
    if exe is None:
        raise FileNotFoundError("no chromium on PATH: install Debian's `chromium` package")
    out = Path(out)
    out.parent.mkdir(parents=True, exist_ok=True)
    with tempfile.TemporaryDirectory(prefix="zencbf-chromium-") as profile:
        cmd = [
            exe,
            "--headless",
            "--no-sandbox",
            "--disable-gpu",
            "--enable-unsafe-swiftshader",
            "--disable-quic",
            "--no-first-run",
            "--disable-background-networking",
            "--disable-component-update",
            "--disable-sync",
            f"--user-data-dir={profile}",
            f"--window-size={size[0]},{size[1]}",
            f"--screenshot={out}",
            f"--virtual-time-budget={budget_ms}",
            url,
        ]
        proc = subprocess.run(cmd, capture_output=True, text=True, timeout=timeout_s)
    if not out.exists() or out.stat().st_size == 0:
        raise RuntimeError(
            f"chromium wrote no screenshot (status {proc.returncode}): {proc.stderr[-2000:]}"
        )
    return out
