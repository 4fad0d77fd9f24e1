"""Headless Chromium driven over the DevTools protocol (the browser test, the docs' shots).

viser draws with WebGL; headless Chromium renders it in software (SwiftShader). A
:class:`HeadlessPage` opens one URL and takes screenshots whenever asked, so a caller
can wait in real time until the page shows what it expects (the page fades in, the
scene arrives over a websocket) instead of guessing one fixed delay. The screenshot is
of the viewport (``size``), as PNG bytes.

Only the standard library and ``websockets`` (installed with viser) are used.
"""

from __future__ import annotations

import base64
import contextlib
import itertools
import json
import os
import re
import shutil
import signal
import subprocess
import tempfile
import threading
import time
from pathlib import Path
from typing import Any

#: names under which Debian (``chromium``) and others install the browser
CHROMIUM_CANDIDATES: tuple[str, ...] = ("chromium", "chromium-browser", "google-chrome")

_DEVTOOLS_RE = re.compile(r"DevTools listening on (ws://\S+)")


def find_chromium() -> str | None:
    """The path of a Chromium binary on PATH, or None."""
    for name in CHROMIUM_CANDIDATES:
        found = shutil.which(name)
        if found:
            return found
    return None


class BrowserError(RuntimeError):
    """Chromium did not start, or a DevTools command failed; the message says which."""


class HeadlessPage:
    """One headless Chromium showing ``url``; use as a context manager.

    ``size``: viewport (width, height) in px. Raises FileNotFoundError without Chromium.
    """

    def __init__(
        self,
        url: str,
        *,
        size: tuple[int, int] = (1280, 800),
        chromium: str | None = None,
        start_timeout_s: float = 30.0,
    ) -> None:
        exe = chromium or find_chromium()
        if exe is None:
            raise FileNotFoundError("no chromium on PATH: install Debian's `chromium` package")
        self.url = url
        self.size = size
        self._profile = tempfile.TemporaryDirectory(
            prefix="zencbf-chromium-", ignore_cleanup_errors=True
        )
        self._proc = subprocess.Popen(
            [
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
                "--remote-debugging-port=0",
                f"--user-data-dir={self._profile.name}",
                f"--window-size={size[0]},{size[1]}",
                "about:blank",
            ],
            stdin=subprocess.DEVNULL,
            stdout=subprocess.DEVNULL,
            stderr=subprocess.PIPE,
            text=True,
            start_new_session=True,  # its renderer and GPU processes end with it (close)
        )
        self._ids = itertools.count(1)
        self._ws: Any = None
        try:
            endpoint = self._devtools_endpoint(start_timeout_s)
            from websockets.sync.client import connect

            self._ws = connect(endpoint, max_size=64 * 1024 * 1024, open_timeout=start_timeout_s)
            # open the page at its URL: navigating a blank target swaps its renderer
            target = self._call("Target.createTarget", {"url": url})["targetId"]
            self._session = self._call(
                "Target.attachToTarget", {"targetId": target, "flatten": True}
            )["sessionId"]
            self._call(
                "Emulation.setDeviceMetricsOverride",
                {"width": size[0], "height": size[1], "deviceScaleFactor": 1, "mobile": False},
                session=True,
            )
        except BaseException:
            self.close()
            raise

    def _devtools_endpoint(self, timeout_s: float) -> str:
        found: list[str] = []
        lines: list[str] = []

        def read() -> None:
            assert self._proc.stderr is not None
            for line in self._proc.stderr:
                lines.append(line)
                m = _DEVTOOLS_RE.search(line)
                if m and not found:
                    found.append(m.group(1))
            # keep draining so chromium never blocks on a full pipe

        threading.Thread(target=read, daemon=True).start()
        deadline = time.monotonic() + timeout_s
        while not found and time.monotonic() < deadline and self._proc.poll() is None:
            time.sleep(0.05)
        if not found:
            raise BrowserError(
                f"chromium did not start its DevTools endpoint: {''.join(lines)[-2000:]}"
            )
        return found[0]

    def _call(
        self, method: str, params: dict | None = None, *, session: bool = False
    ) -> dict[str, Any]:
        msg_id = next(self._ids)
        msg: dict[str, Any] = {"id": msg_id, "method": method, "params": params or {}}
        if session:
            msg["sessionId"] = self._session
        self._ws.send(json.dumps(msg))
        while True:
            reply = json.loads(self._ws.recv(timeout=60))
            if reply.get("id") == msg_id:
                if "error" in reply:
                    raise BrowserError(f"{method} failed: {reply['error']}")
                return reply.get("result", {})

    def evaluate(self, expression: str) -> Any:
        """Run JavaScript ``expression`` in the page; return its (JSON-able) value."""
        result = self._call(
            "Runtime.evaluate",
            {"expression": expression, "returnByValue": True, "awaitPromise": True},
            session=True,
        )
        if "exceptionDetails" in result:
            raise BrowserError(f"page script failed: {result['exceptionDetails']}")
        return result.get("result", {}).get("value")

    def click(self, x: float, y: float) -> None:
        """A left click at viewport pixel (x, y) (press, then release)."""
        for kind in ("mouseMoved", "mousePressed", "mouseReleased"):
            params: dict[str, Any] = {"type": kind, "x": x, "y": y}
            if kind != "mouseMoved":
                params.update(
                    button="left", clickCount=1, buttons=1 if kind == "mousePressed" else 0
                )
            self._call("Input.dispatchMouseEvent", params, session=True)

    def dismiss_notifications(self) -> int:
        """Close the toasts viser shows (e.g. "Software WebGL rendering detected");
        return how many were closed."""
        return int(
            self.evaluate(
                "(() => { const b = document.querySelectorAll("
                "'.mantine-Notification-root button, .mantine-Notification-closeButton');"
                " b.forEach(x => x.click()); return b.length; })()"
            )
            or 0
        )

    def screenshot(self) -> bytes:
        """The viewport now, as PNG bytes."""
        data = self._call("Page.captureScreenshot", {"format": "png"}, session=True)["data"]
        return base64.b64decode(data)

    def save(self, out: str | os.PathLike[str]) -> Path:
        """Save a screenshot to ``out`` (a .png path); return the path."""
        out = Path(out)
        out.parent.mkdir(parents=True, exist_ok=True)
        out.write_bytes(self.screenshot())
        return out

    def close(self) -> None:
        """Close the connection and end Chromium."""
        if self._ws is not None:
            try:
                self._ws.close()
            except Exception:
                pass
            self._ws = None
        for sig in (signal.SIGTERM, signal.SIGKILL):
            with contextlib.suppress(ProcessLookupError, PermissionError):
                os.killpg(self._proc.pid, sig)  # the group this Chromium leads, nothing else
            try:
                self._proc.wait(timeout=5)
                break
            except subprocess.TimeoutExpired:
                continue
        self._profile.cleanup()

    def __enter__(self) -> HeadlessPage:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()


def screenshot(
    url: str,
    out: str | os.PathLike[str],
    *,
    wait_s: float = 4.0,
    size: tuple[int, int] = (1280, 800),
) -> Path:
    """Open ``url``, wait ``wait_s`` seconds, save a PNG screenshot to ``out``."""
    with HeadlessPage(url, size=size) as page:
        time.sleep(wait_s)
        return page.save(out)
