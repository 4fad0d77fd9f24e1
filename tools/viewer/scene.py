"""The 3-D scene of the viewer, seen top-down: map, robots, trails, LiDAR, contacts.

Every kind of thing is one scene node (a point cloud or a set of line segments) whose
arrays are replaced on each update, so the cost of an update does not grow with the
number of nodes. The floor is the plane z = 0; things are drawn at small heights
(``Z_*``) so that bodies lie over trails and trails over the heat map.

Robot bodies are flat discs (unlit, exactly their colour, :func:`body_color`): the
colour of their controller's mode (:data:`MODE_COLORS`) when it reports one, else of
their filter state (:data:`STATE_COLORS`); each robot's trail, goal and LiDAR returns
are drawn in its own colour (:data:`ROBOT_COLORS`); contacts are dark red crosses where
they happened.
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np

from agents import policy
from tools.viewer.heatmap import HeatGrid, heat_image
from tools.viewer.model import ACTIVE, CIRCULATING, FREE, HOLDING, UNKNOWN, RobotView, Snapshot

#: body colour per filter state (RGB); the browser test looks for these pixels
STATE_COLORS: dict[int, tuple[int, int, int]] = {
    FREE: (30, 110, 235),
    ACTIVE: (245, 160, 0),
    CIRCULATING: (150, 60, 220),
    HOLDING: (225, 20, 130),
    UNKNOWN: (140, 140, 140),
}
#: body colour per controller mode (ce-cbf's, :data:`agents.policy.MODES`), RGB, none
#: within the browser test's tolerance of a state colour; a mode not listed here (a
#: plug-in's own) keeps the filter-state colour
MODE_COLORS: dict[str, tuple[int, int, int]] = {
    policy.FREE: (0, 158, 115),
    policy.HOLD: (213, 94, 0),
    policy.ESCAPE: (200, 170, 0),
    policy.YIELDING: (86, 180, 233),
    policy.PUSHING: (120, 60, 20),
}
#: per-robot colours (trail, goal, LiDAR returns), cycled
ROBOT_COLORS: tuple[tuple[int, int, int], ...] = (
    (31, 119, 180),
    (255, 127, 14),
    (44, 160, 44),
    (148, 103, 189),
    (140, 86, 75),
    (227, 119, 194),
    (127, 127, 127),
    (188, 189, 34),
    (23, 190, 207),
    (214, 39, 40),
)
OBSTACLE_COLOR = (60, 60, 70)
CONTACT_COLOR = (150, 0, 0)

Z_HEAT, Z_TRAIL, Z_SCAN, Z_GOAL, Z_BODY, Z_HEADING, Z_CONTACT = (
    0.0005,
    0.002,
    0.004,
    0.006,
    0.010,
    0.012,
    0.020,
)


def body_color(robot: RobotView) -> tuple[int, int, int]:
    """The body colour of ``robot``: its mode's (:data:`MODE_COLORS`) when its latest
    filter record reports a mode the palette has, else its filter state's."""
    return MODE_COLORS.get(robot.mode) or STATE_COLORS[robot.state]


def robot_color(index: int) -> tuple[int, int, int]:
    """The identity colour of the robot at ``index`` in name order."""
    return ROBOT_COLORS[index % len(ROBOT_COLORS)]


def _z(xy: np.ndarray, z: float) -> np.ndarray:
    xy = np.asarray(xy, dtype=np.float32).reshape(-1, 2)
    return np.column_stack((xy, np.full(len(xy), z, dtype=np.float32)))


def _segments3(seg: np.ndarray, z: float) -> np.ndarray:
    """(S, 4) [x0, y0, x1, y1] -> (S, 2, 3) at height z."""
    seg = np.asarray(seg, dtype=np.float32).reshape(-1, 4)
    out = np.empty((len(seg), 2, 3), dtype=np.float32)
    out[:, 0, :2] = seg[:, :2]
    out[:, 1, :2] = seg[:, 2:]
    out[:, :, 2] = z
    return out


def _pair(colors: np.ndarray) -> np.ndarray:
    """Per-segment colours (S, 3) -> per-endpoint colours (S, 2, 3) uint8."""
    colors = np.asarray(colors, dtype=np.uint8).reshape(-1, 3)
    return np.repeat(colors[:, None, :], 2, axis=1)


def disc_mesh(radius: float, *, n: int = 40) -> tuple[np.ndarray, np.ndarray]:
    """A flat disc facing +z: vertices (n+1, 3), faces (n, 3) (counter-clockwise)."""
    ang = np.linspace(0.0, 2.0 * math.pi, n, endpoint=False)
    verts = np.zeros((n + 1, 3), dtype=np.float32)
    verts[1:, 0] = radius * np.cos(ang)
    verts[1:, 1] = radius * np.sin(ang)
    faces = np.array([(0, 1 + i, 1 + (i + 1) % n) for i in range(n)], dtype=np.uint32)
    return verts, faces


def triangulate(polygon: np.ndarray) -> np.ndarray:
    """Ear-clipping triangulation of a simple polygon (V, 2) -> faces (V - 2, 3)."""
    pts = np.asarray(polygon, dtype=float).reshape(-1, 2)
    idx = list(range(len(pts)))
    area = 0.5 * float(
        np.sum(pts[:, 0] * np.roll(pts[:, 1], -1) - np.roll(pts[:, 0], -1) * pts[:, 1])
    )
    if area < 0:
        idx.reverse()

    def cross(o: np.ndarray, a: np.ndarray, b: np.ndarray) -> float:
        return float((a[0] - o[0]) * (b[1] - o[1]) - (a[1] - o[1]) * (b[0] - o[0]))

    faces: list[tuple[int, int, int]] = []
    guard = 0
    while len(idx) > 3 and guard < 10 * len(pts) ** 2:
        guard += 1
        for k in range(len(idx)):
            i0, i1, i2 = idx[k - 1], idx[k], idx[(k + 1) % len(idx)]
            a, b, c = pts[i0], pts[i1], pts[i2]
            if cross(a, b, c) <= 1e-12:
                continue  # reflex or degenerate corner
            inside = False
            for j in idx:
                if j in (i0, i1, i2):
                    continue
                p = pts[j]
                if cross(a, b, p) >= 0 and cross(b, c, p) >= 0 and cross(c, a, p) >= 0:
                    inside = True
                    break
            if not inside:
                faces.append((i0, i1, i2))
                idx.pop(k)
                break
        else:
            break  # no ear found (self-intersecting input): give up on the rest
    if len(idx) == 3:
        faces.append((idx[0], idx[1], idx[2]))
    return np.array(faces, dtype=np.uint32).reshape(-1, 3)


def map_bounds(
    static_map: Any, extra: np.ndarray | None = None
) -> tuple[float, float, float, float]:
    """(xmin, ymin, xmax, ymax) in m of the map's obstacles, goals and ``extra`` (K, 2)."""
    pts = [np.zeros((0, 2))]
    if static_map is not None:
        pts.append(np.asarray(static_map.segments, dtype=float).reshape(-1, 2))
        c = np.asarray(static_map.circles, dtype=float).reshape(-1, 3)
        pts += [c[:, :2] - c[:, 2:3], c[:, :2] + c[:, 2:3]]
        pts.append(np.asarray(static_map.polygon_points, dtype=float).reshape(-1, 2))
        pts.append(np.asarray(static_map.robot_goals, dtype=float).reshape(-1, 2))
    if extra is not None:
        pts.append(np.asarray(extra, dtype=float).reshape(-1, 2))
    allp = np.concatenate(pts)
    allp = allp[np.all(np.isfinite(allp), axis=1)]
    if not len(allp):
        return -1.0, -1.0, 1.0, 1.0
    lo, hi = allp.min(axis=0), allp.max(axis=0)
    return float(lo[0]), float(lo[1]), float(hi[0]), float(hi[1])


class Growable:
    """One scene node drawing a varying number of items (points or line segments).

    viser's browser client keeps a node's colour buffer at the size it was created with,
    so a node whose item count grows loses its colours. So the arrays sent are padded
    (with copies of the first item) to a capacity that only grows, and the node is
    created again, bigger, when the items outgrow it.

    ``make(items, colors)`` creates the node: items (cap, 3) points or (cap, 2, 3)
    segments, colours (cap, 3) resp. (cap, 2, 3) uint8.
    """

    def __init__(self, make: Any) -> None:
        self.make = make
        self.handle: Any | None = None
        self.capacity = 0

    def set(self, items: np.ndarray | None, colors: np.ndarray | None) -> None:
        """Show ``items`` in ``colors`` (same leading length); None or empty hides the node."""
        if items is None or not len(items):
            if self.handle is not None and self.handle.visible:
                self.handle.visible = False
            return
        n = len(items)
        colors = np.asarray(colors, dtype=np.uint8)
        if n > self.capacity:
            self.capacity = max(n, 2 * self.capacity, 16)
            grow = True
        else:
            grow = False
        pad = self.capacity - n
        if pad:
            items = np.concatenate((items, np.repeat(items[:1], pad, axis=0)))
            colors = np.concatenate((colors, np.repeat(colors[:1], pad, axis=0)))
        items = np.ascontiguousarray(items, dtype=np.float32)
        if grow or self.handle is None:
            self.handle = self.make(items, colors)
            return
        self.handle.points = items
        self.handle.colors = colors
        if not self.handle.visible:
            self.handle.visible = True


class SceneView:
    """The scene nodes of one viser server, updated from :class:`Snapshot` objects."""

    def __init__(self, server: Any, *, robot_radius: float = 0.1) -> None:
        self.server = server
        self.scene = server.scene
        self.radius = robot_radius
        self._map_key: str | None = None
        self._labels: dict[str, Any] = {}
        self._heat: Any | None = None
        self.scene.set_up_direction("+z")
        self.scene.configure_default_lights(enabled=True)
        # no HDR environment: its software decode keeps the canvas faded for seconds
        self.scene.configure_environment_map(None)
        self.scene.add_light_ambient("/light", intensity=2.5)  # lit meshes show their colour
        self.scene.world_axes.visible = False
        self._bodies = self._points("/robots/bodies", "circle", lambda: self.radius)
        self._goals = self._points("/robots/goals", "diamond", lambda: 0.04)
        self._scan = self._points("/robots/lidar", "square", lambda: 0.008)
        self._heading = self._segments("/robots/heading", 0.012)
        self._trails = self._segments("/robots/trails", 0.008)
        self._goal_links = self._segments("/robots/goal_links", 0.003)
        self._contacts = self._segments("/contacts", 0.015)

    def _points(self, name: str, shape: str, size: Any) -> Growable:
        # viser draws a point of size s as a disc of radius s (not diameter)
        return Growable(
            lambda pts, cols: self.scene.add_point_cloud(
                name,
                pts,
                cols,
                point_size=size(),
                point_shape=shape,
                point_shading="flat",
                precision="float32",
            )
        )

    def _segments(self, name: str, thickness: float) -> Growable:
        return Growable(
            lambda seg, cols: self.scene.add_line_segments(name, seg, cols, thickness=thickness)
        )

    # ---- static ---------------------------------------------------------------------

    def set_map(self, static_map: Any, *, starts: np.ndarray | None = None) -> tuple[float, ...]:
        """Draw the map's obstacles and a floor grid; return its bounds (see :func:`map_bounds`)."""
        if static_map is not None:
            radius = float(static_map.robot_radius or self.radius)
            if radius != self.radius:
                self.radius = radius
                self._bodies.capacity = 0  # made again, with the new size, on the next update
        bounds = map_bounds(static_map, starts)
        key = "" if static_map is None else static_map.scenario_toml
        if key == self._map_key:
            return bounds
        self._map_key = key
        xmin, ymin, xmax, ymax = bounds
        pad = 0.5
        w, h = xmax - xmin + 2 * pad, ymax - ymin + 2 * pad
        self.scene.add_grid(
            "/map/grid",
            width=math.ceil(w),
            height=math.ceil(h),
            plane="xy",
            cell_size=0.1,
            section_size=1.0,
            position=((xmin + xmax) / 2, (ymin + ymax) / 2, -0.002),
            shadow_opacity=0.0,
        )
        if static_map is None:
            return bounds
        seg = np.asarray(static_map.segments, dtype=float).reshape(-1, 4)
        if len(seg):
            self.scene.add_line_segments(
                "/map/segments",
                _segments3(seg, 0.003),
                np.array(OBSTACLE_COLOR, dtype=np.uint8),
                thickness=0.025,
            )
        circles = np.asarray(static_map.circles, dtype=float).reshape(-1, 3)
        for i, (cx, cy, r) in enumerate(circles):
            v, f = disc_mesh(float(r))
            self.scene.add_mesh_simple(
                f"/map/circle_{i}", v, f, color=OBSTACLE_COLOR, position=(cx, cy, 0.001)
            )
        sizes = np.asarray(static_map.polygon_sizes, dtype=int)
        flat = np.asarray(static_map.polygon_points, dtype=float).reshape(-1, 2)
        start = 0
        for i, n in enumerate(sizes):
            poly = flat[start : start + n]
            start += n
            faces = triangulate(poly)
            if len(faces):
                verts = _z(poly, 0.001)
                self.scene.add_mesh_simple(
                    f"/map/polygon_{i}", verts, faces, color=(150, 150, 160), side="double"
                )
        return bounds

    def set_camera_top_down(self, bounds: tuple[float, ...], *, client: Any | None = None) -> None:
        """Look straight down on ``bounds`` (xmin, ymin, xmax, ymax) (m), +y up on screen."""
        xmin, ymin, xmax, ymax = bounds
        # the panel covers about the right third of a 1280 px window: leave room for it
        half_h = max((ymax - ymin) / 2, (xmax - xmin) / 2 / 1.1, 0.3) + 0.5
        fov = math.radians(50.0)
        height = half_h / math.tan(fov / 2)
        cx = (xmin + xmax) / 2 + 0.5 * half_h
        cy = (ymin + ymax) / 2
        if client is None:
            cam = self.server.initial_camera
            cam.up = (0.0, 1.0, 0.0)
            cam.fov = fov
            cam.look_at = (cx, cy, 0.0)
            cam.position = (cx, cy - 1e-3 * height, height)
            return
        # a page already open: a client camera's position setter drags look_at along,
        # so position first, then look_at, then the up direction
        cam = client.camera
        height = half_h / math.tan(cam.fov / 2)
        cam.position = (cx, cy - 1e-3 * height, height)
        cam.look_at = (cx, cy, 0.0)
        cam.up_direction = (0.0, 1.0, 0.0)

    # ---- dynamic --------------------------------------------------------------------

    def update(self, snap: Snapshot, *, order: list[str]) -> None:
        """Redraw robots, goals, LiDAR returns and contacts from ``snap`` (trails: see
        :meth:`update_trails`).

        ``order``: every robot name, fixing each one's identity colour.
        """
        index = {n: i for i, n in enumerate(order)}
        robots = snap.robots
        ident = [np.array(robot_color(index.get(r.name, 0)), np.uint8) for r in robots]
        self._bodies.set(
            _z([(r.x, r.y) for r in robots], Z_BODY) if robots else None,
            np.array([body_color(r) for r in robots], np.uint8).reshape(-1, 3),
        )
        xyt = np.array([(r.x, r.y, r.yaw) for r in robots], dtype=float).reshape(-1, 3)
        tips = xyt[:, :2] + self.radius * np.column_stack((np.cos(xyt[:, 2]), np.sin(xyt[:, 2])))
        head = np.column_stack((xyt[:, :2], tips))
        self._heading.set(_segments3(head, Z_HEADING), _pair(np.full((len(robots), 3), 255)))
        goal = [(r, col) for r, col in zip(robots, ident, strict=True) if r.goal is not None]
        gcols = np.array([col for _, col in goal], np.uint8).reshape(-1, 3)
        self._goals.set(_z([r.goal for r, _ in goal], Z_GOAL) if goal else None, gcols)
        links = np.array([(r.x, r.y, r.goal[0], r.goal[1]) for r, _ in goal]).reshape(-1, 4)
        self._goal_links.set(_segments3(links, Z_TRAIL), _pair(gcols))
        pts, pcols = [], []
        for r, col in zip(robots, ident, strict=True):
            if len(r.returns):
                pts.append(r.returns)
                pcols.append(np.tile((col * 0.7).astype(np.uint8), (len(r.returns), 1)))
        self._scan.set(
            _z(np.concatenate(pts), Z_SCAN) if pts else None,
            np.concatenate(pcols) if pcols else None,
        )
        cx = snap.contacts
        d = 0.05
        crosses = np.concatenate(
            (
                np.column_stack((cx[:, 0] - d, cx[:, 1] - d, cx[:, 0] + d, cx[:, 1] + d)),
                np.column_stack((cx[:, 0] - d, cx[:, 1] + d, cx[:, 0] + d, cx[:, 1] - d)),
            )
        )
        self._contacts.set(
            _segments3(crosses, Z_CONTACT), _pair(np.tile(CONTACT_COLOR, (len(crosses), 1)))
        )
        self._update_labels(robots)

    def update_trails(self, snap: Snapshot, *, order: list[str]) -> None:
        """Redraw the trails (the bulk of the data; refreshed at the panel's slower rate)."""
        index = {n: i for i, n in enumerate(order)}
        segs, cols = [], []
        for r in snap.robots:
            if len(r.trail) >= 2:
                segs.append(np.column_stack((r.trail[:-1], r.trail[1:])))
                col = np.array(robot_color(index.get(r.name, 0)), np.uint8)
                cols.append(np.tile(col, (len(r.trail) - 1, 1)))
        self._trails.set(
            _segments3(np.concatenate(segs), Z_TRAIL) if segs else None,
            _pair(np.concatenate(cols)) if cols else None,
        )

    def _update_labels(self, robots: list[Any]) -> None:
        for r in robots:
            label = self._labels.get(r.name)
            pos = (r.x + self.radius, r.y + self.radius, Z_CONTACT)
            if label is None:
                self._labels[r.name] = self.scene.add_label(
                    f"/labels/{r.name}", r.name, position=pos, font_screen_scale=0.8
                )
            else:
                label.position = pos

    def update_heat(
        self, points: np.ndarray | None, *, center: tuple[float, float], params: Any, half: float
    ) -> None:
        """Show the selected robot's GP safety function around ``center`` (None hides it)."""
        if points is None:
            if self._heat is not None:
                self._heat.visible = False
            return
        grid = HeatGrid(center=center, half_width=half, n=96)
        img = heat_image(points, grid, params=params)[::-1]  # viser: image row 0 at -y
        if self._heat is None:
            self._heat = self.scene.add_image(
                "/heat",
                img,
                render_width=2 * half,
                render_height=2 * half,
                format="png",
                position=(center[0], center[1], Z_HEAT),
                cast_shadow=False,
                receive_shadow=False,
            )
        else:
            self._heat.image = img
            self._heat.position = (center[0], center[1], Z_HEAT)
            self._heat.visible = True
