"""The viewer's update loop: a source's :class:`RunState` -> scene and panel, N times a second.

In a replay the loop owns the shown time (advanced by wall time x speed while playing,
moved by the timeline); live it shows the newest sim time. Clicking the floor selects
the robot under the cursor, or (live, "click sets goal" on) sends the selected robot's
goal there.
"""

from __future__ import annotations

import math
import threading
import time
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from tools.viewer.model import RunState
from tools.viewer.panel import Panel
from tools.viewer.scene import SceneView

#: the heat map covers this half-width (m) around the selected robot
HEAT_HALF_WIDTH = 0.8
#: slow parts of a frame (heat map, plots, status table) are refreshed at this rate (Hz)
SLOW_RATE_HZ = 4.0


@dataclass
class FrameStats:
    """Wall time of each frame's update (s), for the exit line and the benchmark."""

    durations: list[float] = field(default_factory=list)

    def add(self, seconds: float) -> None:
        self.durations.append(seconds)
        if len(self.durations) > 10_000:
            del self.durations[:5_000]

    def summary(self) -> str:
        if not self.durations:
            return "no frames"
        d = np.asarray(self.durations) * 1e3
        return (
            f"{len(d)} frames, update {d.mean():.1f} ms mean, {np.percentile(d, 95):.1f} ms p95,"
            f" {d.max():.1f} ms max"
        )


class Viewer:
    """Ties a :class:`RunState` to a viser server's scene and panel.

    ``live``: a :class:`tools.viewer.live_source.LiveSource` for a live run (goal
    clicks go through it), None for a replay of ``state`` over ``state.time_span()``.
    While no page is open nothing is drawn (``draw_without_clients`` draws anyway, for
    the benchmark).
    """

    def __init__(
        self,
        server: Any,
        state: RunState,
        *,
        title: str,
        live: Any | None = None,
        start_time: float | None = None,
        paused: bool = False,
        speed: float = 1.0,
        rate_hz: float = 15.0,
        draw_without_clients: bool = False,
    ) -> None:
        self.server = server
        self.state = state
        self.live = live
        self.rate_hz = rate_hz
        self.draw_without_clients = draw_without_clients
        self.stats = FrameStats()
        self.scene = SceneView(server)
        span = None if live is not None else state.time_span()
        self.t = span[0] if span else 0.0
        if span is not None and start_time is not None:
            self.t = min(max(start_time, span[0]), span[1])
        self.span = span
        self.panel = Panel(
            server,
            title=title,
            names=state.robot_names(),
            replay_span=span,
            start_time=self.t if span is not None else None,
            paused=paused,
            speed=speed,
        )
        self._map_drawn: Any = object()
        self._bounds: tuple[float, ...] | None = None
        self._last_slow = -math.inf
        self._last_wall = time.monotonic()
        self._last_heat_key: tuple | None = None
        self._last_key: tuple | None = None
        self._snap: Any = None
        self._slow_stale = False
        self._chosen: tuple | None = None
        self.goals_sent = 0
        self._sync_map()
        server.scene.on_click()(self._on_click)

    # ---- the loop ---------------------------------------------------------------------

    def run(self, stop: threading.Event) -> None:
        """Update at :attr:`rate_hz` until ``stop`` is set."""
        period = 1.0 / self.rate_hz
        while not stop.is_set():
            t0 = time.monotonic()
            self.step()
            spent = time.monotonic() - t0
            self.stats.add(spent)
            stop.wait(max(0.0, period - spent))

    def step(self) -> None:
        """One frame: advance the time, redraw the scene, refresh the panel."""
        now = time.monotonic()
        wall_dt, self._last_wall = now - self._last_wall, now
        c = self.panel.take()
        self._sync_map()
        if self.span is None:
            self.t = self.state.latest_time()
            names = self.state.robot_names()
            if names:
                self.panel.set_names(names)
            note = "(live)" if not self.state.finished else "(run finished)"
        else:
            t0, t1 = self.span
            if c.seek is not None:
                self.t = c.seek
            elif c.playing:
                self.t = min(self.t + wall_dt * c.speed, t1)
            self.t = min(max(self.t, t0), t1)
            note = "(replay)" if c.playing else "(paused)"
        if not self.draw_without_clients and not self.server.get_clients():
            self._last_key = None  # nobody looks: send nothing, redraw all once a page opens
            return
        key = (self.t, note, c.selected, c.heat, len(self.state.events), len(self.state.robots))
        if key != self._last_key:
            self._last_key = key
            self.panel.show_time(self.t, note=note)
            self._snap = self.state.snapshot(self.t)
            self.scene.update(self._snap, order=self.state.robot_names())
            self._slow_stale = True
        # nothing new: send nothing (a paused replay costs the browser no work)
        chosen = (c.selected, c.heat)
        slow_due = now - self._last_slow >= 1.0 / SLOW_RATE_HZ
        if self._slow_stale and (slow_due or c.seek is not None or chosen != self._chosen):
            self._last_slow = now
            self._chosen = chosen
            self._slow_stale = False
            self.panel.show_status(self._snap)
            self.scene.update_trails(self._snap, order=self.state.robot_names())
            self._slow(self._snap, c)

    def _slow(self, snap: Any, c: Any) -> None:
        sel = next((r for r in snap.robots if r.name == c.selected), None)
        if sel is None:
            self.scene.update_heat(None, center=(0, 0), params=None, half=HEAT_HALF_WIDTH)
            return
        self.panel.show_history(self.state.history(sel.name, self.t, 20.0))
        if not c.heat:
            self.scene.update_heat(None, center=(0, 0), params=None, half=HEAT_HALF_WIDTH)
            self._last_heat_key = None
            return
        key = (sel.name, round(self.t, 3))
        if key == self._last_heat_key:
            return
        self._last_heat_key = key
        self.scene.update_heat(
            self.state.gp_points(sel.name, self.t),
            center=(sel.x, sel.y),
            params=self.state.params.get(sel.name),
            half=HEAT_HALF_WIDTH,
        )

    def _sync_map(self) -> None:
        m = self.state.static_map
        if m is self._map_drawn:
            return
        self._map_drawn = m
        starts = [tr.pose.rows[0, 1:3] for tr in self.state.robots.values() if len(tr.pose)]
        self._bounds = self.scene.set_map(m, starts=np.array(starts).reshape(-1, 2))
        self.scene.set_camera_top_down(self._bounds)
        for client in self.server.get_clients().values():
            self.scene.set_camera_top_down(self._bounds, client=client)

    # ---- input ------------------------------------------------------------------------

    def _on_click(self, event: Any) -> None:
        self.click_floor(event.ray_origin, event.ray_direction)

    def click_floor(
        self, origin: tuple[float, float, float], direction: tuple[float, float, float]
    ) -> str:
        """A click along the ray ``origin + s * direction`` (m, world frame).

        On a robot (within 1.5 radii of where the ray meets the floor z = 0) it selects
        that robot; elsewhere, live and with "click sets goal" on, it sends the selected
        robot's goal there. Returns what it did: ``"select NAME"``, ``"goal NAME"`` or
        ``""`` (a ray that misses the floor, or a replay).
        """
        ox, oy, oz = origin
        dx, dy, dz = direction
        if abs(dz) < 1e-9 or -oz / dz <= 0:
            return ""
        s = -oz / dz
        x, y = ox + s * dx, oy + s * dy
        snap = self.state.snapshot(self.t)
        hit = [r for r in snap.robots if math.hypot(r.x - x, r.y - y) <= 1.5 * self.scene.radius]
        if hit:
            name = min(hit, key=lambda r: math.hypot(r.x - x, r.y - y)).name
            with self.panel.lock:
                self.panel.controls.selected = name
            self.panel.robot.value = name
            return f"select {name}"
        c = self.panel.peek()
        if self.live is not None and c.click_goal and c.selected:
            self.live.publish_goal(c.selected, x, y)
            self.goals_sent += 1
            return f"goal {c.selected}"
        return ""
