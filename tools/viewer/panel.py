"""The GUI panel: sim time, robot choice, per-robot status, small plots, replay controls.

The panel only shows things and records what the user asked for (:class:`Controls`);
the update loop (:mod:`tools.viewer.app`) reads those requests and acts on them.
"""

from __future__ import annotations

import threading
from dataclasses import dataclass
from typing import Any

import numpy as np

from tools.viewer.model import STATE_NAMES, Snapshot
from tools.viewer.scene import MODE_COLORS, STATE_COLORS

SPEEDS: tuple[str, ...] = ("0.25", "0.5", "1", "2", "4", "8")
PLOT_WINDOW_S = 20.0


@dataclass
class Controls:
    """What the user asked for, shared between viser's callback threads and the loop.

    ``seek``: a sim time (s) the user dragged the timeline to, consumed by the loop.
    """

    selected: str | None = None
    playing: bool = True
    speed: float = 1.0
    seek: float | None = None
    heat: bool = True
    click_goal: bool = True


def _chip(color: tuple[int, int, int], name: str) -> str:
    return (
        f'<span style="display:inline-block;width:10px;height:10px;border-radius:5px;'
        f'background:rgb{color};margin:0 3px 0 8px"></span>{name}'
    )


def legend_html() -> str:
    """The colour key: the controller modes (a robot whose controller reports a mode
    has its mode's colour), then the filter states (the others)."""
    modes = " ".join(_chip(c, m) for m, c in MODE_COLORS.items())
    states = " ".join(_chip(STATE_COLORS[s], STATE_NAMES[s]) for s in sorted(STATE_COLORS))
    return (
        f'<div style="font-size:0.8em">mode: {modes}</div>'
        f'<div style="font-size:0.8em">no mode: {states}</div>'
    )


def _mode_cell(mode: str, sense: int) -> str:
    """The panel's mode column: the mode and its circulation sense (+/-), or "-"."""
    if not mode:
        return "-"
    return mode + {1: " +", -1: " -"}.get(sense, "")


class Panel:
    """The viser GUI of the viewer; ``replay`` adds the timeline, ``live`` the goal click."""

    def __init__(
        self,
        server: Any,
        *,
        title: str,
        names: list[str],
        replay_span: tuple[float, float] | None = None,
        start_time: float | None = None,
        paused: bool = False,
        speed: float = 1.0,
    ) -> None:
        """Long on purpose: the panel is laid out here top to bottom, in the order it appears on
        screen."""
        gui = server.gui
        self.gui = gui
        self.lock = threading.Lock()
        self.controls = Controls(
            selected=names[0] if names else None, playing=not paused, speed=speed
        )
        self._names = list(names)
        gui.configure_theme(control_width="large")
        gui.add_markdown(f"**zencbf** · {title}")
        self.time_md = gui.add_markdown("sim time: -")
        gui.add_html(legend_html())
        self.slider = None
        if replay_span is not None:
            t0, t1 = replay_span
            t1 = max(t1, t0 + 0.02)
            initial = min(max(start_time if start_time is not None else t0, t0), t1)
            self.slider = gui.add_slider("time (s)", t0, t1, 0.02, initial)
            self.play = gui.add_button("pause" if not paused else "play")
            options = SPEEDS if f"{speed:g}" in SPEEDS else (*SPEEDS, f"{speed:g}")
            self.speed = gui.add_dropdown("speed", options, initial_value=f"{speed:g}")

            @self.slider.on_update
            def _(event: Any) -> None:
                if event.client is not None:  # the user moved it (not the loop)
                    with self.lock:
                        self.controls.seek = float(self.slider.value)

            @self.play.on_click
            def _(_: Any) -> None:
                with self.lock:
                    self.controls.playing = not self.controls.playing
                    playing = self.controls.playing
                self.play.label = "pause" if playing else "play"

            @self.speed.on_update
            def _(_: Any) -> None:
                with self.lock:
                    self.controls.speed = float(self.speed.value)

        self.robot = gui.add_dropdown(
            "robot", tuple(names) or ("-",), initial_value=names[0] if names else "-"
        )
        self.heat = gui.add_checkbox("GP heat map", True)
        self.click = None
        if replay_span is None:
            self.click = gui.add_checkbox("click sets goal", True, hint="click on the floor")

            @self.click.on_update
            def _(_: Any) -> None:
                with self.lock:
                    self.controls.click_goal = bool(self.click.value)

        @self.robot.on_update
        def _(_: Any) -> None:
            with self.lock:
                self.controls.selected = str(self.robot.value)

        @self.heat.on_update
        def _(_: Any) -> None:
            with self.lock:
                self.controls.heat = bool(self.heat.value)

        self.plots = {
            key: gui.add_uplot(
                (np.zeros(2), np.zeros(2)),
                ({"label": "t (s)"}, {"label": label, "stroke": color, "width": 1.5}),
                title=label,
                scales={"x": {"time": False}},
                legend={"show": False},
                height=110,
                aspect=2.5,
            )
            for key, label, color in (
                ("k_cir", "k_cir", "#7b3fd0"),
                ("closest", "closest return (m)", "#1f77b4"),
                ("u", "|u| (m/s)", "#d95f02"),
            )
        }
        self.status_md = gui.add_markdown("")
        self._last_status = ""

    def set_names(self, names: list[str]) -> None:
        """Offer these robots in the dropdown (a live run may grow)."""
        if names == self._names:
            return
        self._names = list(names)
        self.robot.options = tuple(names)
        with self.lock:
            if self.controls.selected not in names:
                self.controls.selected = names[0]
                self.robot.value = names[0]

    def take(self) -> Controls:
        """A copy of the controls, with ``seek`` consumed."""
        with self.lock:
            c = Controls(**vars(self.controls))
            self.controls.seek = None
        return c

    def peek(self) -> Controls:
        """A copy of the controls, leaving ``seek`` in place."""
        with self.lock:
            return Controls(**vars(self.controls))

    def show_time(self, t: float, *, note: str = "") -> None:
        """Show the sim time ``t`` (s); the timeline follows it in a replay."""
        self.time_md.content = f"sim time: **{t:.2f} s** {note}"
        if self.slider is not None:
            lo, hi = self.slider.min, self.slider.max
            self.slider.value = float(min(max(round(t / 0.02) * 0.02, lo), hi))

    def show_status(self, snap: Snapshot) -> None:
        """The per-robot table: status, speed, filter state, controller mode."""
        rows = ["| robot | status | speed | filter | mode |", "|:--|:--|--:|:--|:--|"]
        for r in snap.robots:
            rows.append(
                f"| {r.name} | {r.status} | {r.speed:.2f} m/s | {STATE_NAMES[r.state]} "
                f"| {_mode_cell(r.mode, r.sense)} |"
            )
        if len(snap.contacts):
            rows.append(f"\ncontacts so far: **{len(snap.contacts)}**")
        text = "\n".join(rows)
        if text != self._last_status:
            self.status_md.content = text
            self._last_status = text

    def show_history(self, hist: dict[str, np.ndarray]) -> None:
        """Refresh the three plots of the selected robot."""
        pairs = {
            "k_cir": (hist["t_filter"], hist["k_cir"]),
            "closest": (hist["t_scan"], hist["closest"]),
            "u": (hist["t_filter"], hist["u"]),
        }
        for key, (x, y) in pairs.items():
            if len(x) > 400:  # plenty for a 300-pixel plot
                idx = np.linspace(0, len(x) - 1, 400).astype(int)
                x, y = x[idx], y[idx]
            if len(x) < 2:
                x, y = np.zeros(2), np.zeros(2)
            self.plots[key].data = (np.asarray(x, float), np.asarray(y, float))
