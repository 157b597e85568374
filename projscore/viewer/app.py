"""``projscore view``: the scene in the browser, served by :mod:`viser` (its own web client, works offline).

:class:`SceneViewer` draws a :class:`SceneContent` into a viser server and
wires the GUI: layer switches, the colour source of the cells, the heat map's
yaw (best over the yaws, or one), and the pose query (a click on the floor, or
X, Y and a radius typed in) answered from the score grid, or by PSO on request.
"""

from __future__ import annotations

import errno
import math
import socket
import threading
import time
from dataclasses import dataclass

import numpy as np
import viser
import viser.transforms as vtf

from ..errors import ProjscoreError
from ..io.scores import SURFACE_CORNER_COLUMNS
from . import colors, geometry
from .content import FloorImage, SceneContent, merge_drawing
from .export import HEATMAP_LIFT_M, OCCUPANCY_LIFT_M
from .pose import PoseView, find_pose, pose_view

HIDDEN_AT_START = ("Ceiling", "Floor cells", "B_other cells", "Ground truth labels")
MERGE_LIFT_M = 0.05
"""Height above the floor of the drawn wall pieces and gaps, metres."""
PIECE_RGB, BRIDGED_RGB, KEPT_RGB = (40, 90, 200), (30, 160, 60), (210, 40, 40)
"""Layers switched off when the viewer opens (the ceiling hides the room, floor cells hide the heat map)."""

TOP_VIEW_FOV_RAD = math.radians(60.0)
"""Vertical field of view of the viewer's camera presets."""


@dataclass(frozen=True)
class CameraView:
    """A camera pose of the viewer: where it is, what it looks at, which way is up on screen."""

    position: tuple[float, float, float]
    look_at: tuple[float, float, float]
    up: tuple[float, float, float]
    fov_rad: float = TOP_VIEW_FOV_RAD

    def pixel_of(self, point: np.ndarray, width_px: float, height_px: float) -> tuple[float, float]:
        """Screen pixel (x right, y down) of a world point seen by this camera on a canvas of that size."""
        eye, target = np.asarray(self.position, float), np.asarray(self.look_at, float)
        forward = (target - eye) / np.linalg.norm(target - eye)
        right = np.cross(forward, np.asarray(self.up, float))
        right /= np.linalg.norm(right)
        down = np.cross(forward, right)
        rel = np.asarray(point, float) - eye
        depth = float(rel @ forward)
        focal = 0.5 * height_px / math.tan(0.5 * self.fov_rad)
        return 0.5 * width_px + focal * float(rel @ right) / depth, 0.5 * height_px + focal * float(
            rel @ down
        ) / depth


def top_view(content: SceneContent) -> CameraView:
    """Straight down on the reach grid's centre, high enough that the grid fits a square canvas."""
    lo, hi = content.floor_bounds()
    centre = 0.5 * (lo + hi)
    half = 0.5 * float(np.max(hi - lo)) * 1.1
    height = half / math.tan(0.5 * TOP_VIEW_FOV_RAD)
    z = content.floor_z
    return CameraView(
        (float(centre[0]), float(centre[1]), z + height),
        (float(centre[0]), float(centre[1]), z),
        (0.0, 1.0, 0.0),
    )


def oblique_view(content: SceneContent) -> CameraView:
    """From above the grid's lower edge, about 60 degrees down onto its centre."""
    lo, hi = content.floor_bounds()
    centre = 0.5 * (lo + hi)
    span = float(np.max(hi - lo))
    z = content.floor_z
    eye = (float(centre[0]), float(centre[1] - 0.5 * span), z + 0.9 * span)
    return CameraView(eye, (float(centre[0]), float(centre[1]), z), (0.0, 0.0, 1.0))


def pose_camera(content: SceneContent, view: PoseView) -> CameraView:
    """From behind the robot and above the walls (the ceiling hidden), looking at the content on the wall."""
    x, y, _ = view.plan.robot_pose
    target = view.plan.content_corners_m.mean(axis=0)
    back = np.array([x, y]) - target[:2]
    back /= max(float(np.linalg.norm(back)), 1e-9)
    eye = (float(x + 1.5 * back[0]), float(y + 1.5 * back[1]), content.floor_z + 4.0)
    return CameraView(eye, tuple(float(v) for v in target), (0.0, 0.0, 1.0))


def floor_point(origin, direction, floor_z: float) -> tuple[float, float] | None:
    """Where a click ray meets the floor plane, snapped to the millimetre; None if it points away."""
    o, d = np.asarray(origin, float), np.asarray(direction, float)
    if abs(d[2]) < 1e-9:
        return None
    t = (floor_z - o[2]) / d[2]
    if t <= 0:
        return None
    p = o + t * d
    return round(float(p[0]), 3), round(float(p[1]), 3)


def _wxyz(u: np.ndarray, v: np.ndarray) -> np.ndarray:
    """Quaternion of the frame with x along ``u`` and y along ``v`` (both unit, orthogonal)."""
    rotation = np.column_stack([u, v, np.cross(u, v)])
    return vtf.SO3.from_matrix(rotation).wxyz


class SceneViewer:
    """One scene drawn into a viser server, with its GUI."""

    def __init__(self, server: viser.ViserServer, content: SceneContent, image_rgb: np.ndarray | None = None):
        self.server, self.content, self.image_rgb = server, content, image_rgb
        self.pose: PoseView | None = None
        self._lock = threading.Lock()
        self._scorer = None
        self.cell_nodes: dict[str, object] = {}
        self.layer_boxes: dict[str, object] = {}
        self.truth_labels: list = []
        server.scene.set_up_direction("+z")
        server.scene.configure_default_lights(cast_shadow=False)
        server.gui.configure_theme(control_width="large")
        self._draw_static()
        self._build_gui()
        server.on_client_connect(lambda client: self.set_camera(client, oblique_view(content)))
        server.scene.on_click()(self._on_click)

    # ------------------------------------------------------------------ drawing

    def _add_floor_image(self, name: str, layer: FloorImage, lift_m: float):
        cx, cy = layer.center_xy
        return self.server.scene.add_image(
            name,
            layer.rgba,
            layer.width_m,
            layer.height_m,
            format="png",
            position=(cx, cy, self.content.floor_z + lift_m),
            cast_shadow=False,
            receive_shadow=False,
        )

    def _draw_cells(self, source: str) -> None:
        c, scene = self.content, self.server.scene
        centers = c.cell_centers().astype(np.float32)
        rgb, ceil, floor = c.cell_rgb(source), c.ceiling_mask(), c.floor_mask()
        size = float(c.voxel_map.voxel_size)
        shown = getattr(self, "layer_boxes", {})
        for name, pick, label in (
            ("/map/cells", ~ceil & ~floor, "Cells"),
            ("/map/ceiling", ceil, "Ceiling"),
            ("/map/floor", floor, "Floor cells"),
        ):
            visible = shown[label].value if label in shown else label not in HIDDEN_AT_START
            self.cell_nodes[label] = scene.add_point_cloud(
                name, centers[pick], rgb[pick], point_size=size, precision="float32", visible=visible
            )

    def _draw_static(self) -> None:
        c, scene = self.content, self.server.scene
        self._draw_cells("semantic")
        self.wall_nodes, self.label_nodes = [], []
        for i, wall in enumerate(c.walls.walls):
            self.wall_nodes.append(
                scene.add_mesh_trimesh(
                    f"/walls/wall_{i:03d}", geometry.wall_box(wall), cast_shadow=False, receive_shadow=False
                )
            )
            top = np.r_[0.5 * (np.asarray(wall.p0) + np.asarray(wall.p1)), wall.z_max + 0.1]
            self.label_nodes.append(scene.add_label(f"/walls/ids/wall_{i:03d}", f"wall {i}", position=top))
        other = c.walls.other_ijk
        other_xyz = (c.walls.origin + (other.astype(np.float64) + 0.5) * c.walls.voxel_size).astype(
            np.float32
        )
        self.other = scene.add_point_cloud(
            "/walls/other",
            other_xyz,
            (110, 110, 110),
            point_size=0.5 * c.walls.voxel_size,
            precision="float32",
            visible=False,
        )
        self.merge_nodes = self._draw_merges()
        self.floor = self._add_floor_image("/floor/occupancy", c.floor_layer(), OCCUPANCY_LIFT_M)
        self.heat = self._add_floor_image("/floor/heatmap", c.heat_layer(), HEATMAP_LIFT_M)
        self.truth = self._draw_ground_truth()

    def _draw_merges(self) -> list:
        """Each wall's pieces (blue), its bridged gaps (green) and the gaps kept between walls (red), with
        why, for a method that merges pieces (``wall_merges.json``)."""
        c = self.content
        if c.wall_merges is None:
            return []
        drawing, scene, nodes = merge_drawing(c.wall_merges, c.floor_z + MERGE_LIFT_M), self.server.scene, []
        for name, segs, rgb in (
            ("pieces", drawing.pieces, PIECE_RGB),
            ("bridged", drawing.bridged, BRIDGED_RGB),
            ("kept", drawing.kept, KEPT_RGB),
        ):
            if len(segs):
                nodes.append(
                    scene.add_line_segments(
                        f"/merges/{name}", segs, rgb, thickness=0.04, thickness_units="world"
                    )
                )
        for i, (text, middle) in enumerate(drawing.gap_labels):
            nodes.append(scene.add_label(f"/merges/why/gap_{i:03d}", text, position=middle))
        return nodes

    def _draw_ground_truth(self) -> list:
        """Free regions and blocked parts of every ground-truth wall, and the TP/FP surfaces."""
        c = self.content
        if c.ground_truth is None:
            return []
        nodes = []
        for gw, entry in zip(c.ground_truth.walls, c.ground_truth_doc["walls"]):
            nodes += self._draw_wall_truth(gw, entry.get("blocked", []))
        return nodes + self._draw_judged_surfaces()

    def _draw_wall_truth(self, gw, blocked: list[dict]) -> list:
        """A wall's free mask (green, on the wall's plane) and its blocked boxes (red, labelled by reason)."""
        scene = self.server.scene
        u, normal, up = np.r_[gw.direction, 0.0], np.r_[gw.normal, 0.0], np.array([0.0, 0.0, 1.0])
        n_v, n_u = gw.mask.shape
        rgba = np.zeros((n_v, n_u, 4), np.uint8)
        rgba[gw.mask] = colors.FREE_REGION_RGBA
        lift = 0.8 * geometry.content_lift_m(self.content.voxel_map.voxel_size)  # behind a pose's content
        base = np.r_[gw.p0, gw.z_min_m] + lift * normal
        nodes = [
            scene.add_image(
                f"/ground_truth/free/wall_{gw.wall_id:03d}",
                np.ascontiguousarray(rgba[::-1]),
                n_u * gw.resolution_m,
                n_v * gw.resolution_m,
                format="png",
                wxyz=_wxyz(u, up),
                position=base + 0.5 * gw.resolution_m * (n_u * u + n_v * up),
                cast_shadow=False,
                receive_shadow=False,
            )
        ]
        for j, block in enumerate(blocked):
            z0, z1 = gw.z_min_m + float(block["z0_m"]), gw.z_min_m + float(block["z1_m"])
            a = np.r_[gw.p0, 0.0] + float(block["u0_m"]) * u + (lift + 0.01) * normal
            b = np.r_[gw.p0, 0.0] + float(block["u1_m"]) * u + (lift + 0.01) * normal
            quad = np.array([a + z0 * up, b + z0 * up, b + z1 * up, a + z1 * up])
            name = f"wall_{gw.wall_id:03d}_{j}"
            nodes.append(
                scene.add_line_segments(
                    f"/ground_truth/blocked/{name}",
                    geometry.outline_segments(quad),
                    (200, 60, 60),
                    thickness=0.02,
                )
            )
            self.truth_labels.append(
                scene.add_label(
                    f"/ground_truth/labels/{name}",
                    str(block.get("reason", "")),
                    position=quad.mean(axis=0),
                    visible=False,
                )
            )
        return nodes

    def _draw_judged_surfaces(self) -> list:
        """The merged surfaces outlined green (true positive) or red (false positive)."""
        judged = self.content.surface_judgement
        if judged is None or not len(judged):
            return []
        corners = judged[list(SURFACE_CORNER_COLUMNS)].to_numpy(np.float64).reshape(-1, 4, 3)
        nodes = []
        for label, rgb in (("TP", colors.TRUE_POSITIVE_RGB), ("FP", colors.FALSE_POSITIVE_RGB)):
            pick = (judged["label"] == label).to_numpy()
            if pick.any():
                segs = np.concatenate([geometry.outline_segments(q) for q in corners[pick]])
                nodes.append(
                    self.server.scene.add_line_segments(
                        f"/ground_truth/surfaces_{label}", segs, rgb, thickness=0.025
                    )
                )
        return nodes

    def draw_pose(self, view: PoseView) -> None:
        """Draw the robot, the projector frustum and the content on the wall rectangle."""
        scene, plan, c = self.server.scene, view.plan, self.content
        x, y, heading = plan.robot_pose
        pc = c.config.projector
        scene.add_mesh_trimesh(
            "/pose/robot",
            geometry.robot(x, y, heading, c.floor_z, float(c.reach.robot_radius_m), float(pc.height_m)),
            cast_shadow=False,
            receive_shadow=False,
        )
        eye = plan.projector_to_map[:3, 3]
        scene.add_line_segments(
            "/pose/frustum",
            geometry.frustum_segments(eye, view.image_corners_m),
            geometry.FRUSTUM_RGBA[:3],
            thickness=0.015,
        )
        lift = geometry.content_lift_m(c.voxel_map.voxel_size) + 0.01
        scene.add_line_segments(
            "/pose/rectangle",
            geometry.outline_segments(geometry.lifted_toward(plan.rect_corners_m, eye, lift)),
            geometry.RECTANGLE_RGBA[:3],
            thickness=0.02,
        )
        q = geometry.lifted_toward(
            plan.content_corners_m, eye, geometry.content_lift_m(c.voxel_map.voxel_size)
        )
        u, v = q[1] - q[0], q[3] - q[0]
        width, height = float(np.linalg.norm(u)), float(np.linalg.norm(v))
        scene.add_image(
            "/pose/content",
            view.content,
            width,
            height,
            format="jpeg",
            wxyz=_wxyz(u / width, v / height),
            position=q.mean(axis=0),
            cast_shadow=False,
            receive_shadow=False,
        )

    # ------------------------------------------------------------------ GUI

    def _build_gui(self) -> None:
        gui, c = self.server.gui, self.content
        gui.add_markdown(f"**{c.key}**: {len(c.voxel_map)} cells, {len(c.walls.walls)} walls")
        with gui.add_folder("Layers"):
            sources = ("semantic", "rgb") if c.voxel_map.rgb_mean is not None else ("semantic",)
            source = gui.add_dropdown("Cell colours", sources, initial_value="semantic")
            source.on_update(lambda _: self._draw_cells(source.value))
            toggles = {
                "Cells": lambda: [self.cell_nodes["Cells"]],
                "Ceiling": lambda: [self.cell_nodes["Ceiling"]],
                "Floor cells": lambda: [self.cell_nodes["Floor cells"]],
                "Walls": lambda: self.wall_nodes,
                "Wall ids": lambda: self.label_nodes,
                "B_other cells": lambda: [self.other],
                "Occupancy / reachable": lambda: [self.floor],
                "Heat map": lambda: [self.heat],
            }
            if self.merge_nodes:
                toggles["Wall merges"] = lambda: self.merge_nodes
            if self.truth:
                toggles["Ground truth"] = lambda: self.truth
            if self.truth_labels:
                toggles["Ground truth labels"] = lambda: self.truth_labels
            for label, nodes in toggles.items():
                box = gui.add_checkbox(label, initial_value=label not in HIDDEN_AT_START)
                box.on_update(
                    lambda ev, nodes=nodes: [setattr(n, "visible", ev.target.value) for n in nodes()]
                )
                self.layer_boxes[label] = box
        if c.wall_merges is not None:
            with gui.add_folder("Wall merges", expand_by_default=False):
                gui.add_markdown(merge_drawing(c.wall_merges, c.floor_z).summary)
        with gui.add_folder("Heat map"):
            n_yaw = int(c.scores.score.shape[2])
            self.yaw = gui.add_slider(
                "Yaw index (-1 = best)", min=-1, max=max(n_yaw - 1, 0), step=1, initial_value=-1
            )
            self.yaw_md = gui.add_markdown("best over the yaws")
            self.yaw.on_update(lambda _: self._redraw_heat())
        with gui.add_folder("Pose"):
            lo, hi = c.floor_bounds()
            mid = 0.5 * (lo + hi)
            self.x_in = gui.add_number("X (m)", initial_value=round(float(mid[0]), 3), step=0.001)
            self.y_in = gui.add_number("Y (m)", initial_value=round(float(mid[1]), 3), step=0.001)
            self.r_in = gui.add_number(
                "Radius (m)", initial_value=float(c.config.query.radius_m), min=0.05, step=0.05
            )
            gui.add_button("Best pose (grid)").on_click(lambda _: self.query("grid"))
            gui.add_button("Best pose (PSO)").on_click(lambda _: self.query("pso"))
            self.pose_md = gui.add_markdown("Click the floor, or type X, Y and press a button.")
        with gui.add_folder("Camera"):
            gui.add_button("Top view").on_click(lambda ev: self.set_camera(ev.client, top_view(c)))
            gui.add_button("Oblique view").on_click(lambda ev: self.set_camera(ev.client, oblique_view(c)))
            gui.add_button("Behind the robot").on_click(
                lambda ev: self.pose and self.set_camera(ev.client, pose_camera(c, self.pose))
            )

    def _redraw_heat(self) -> None:
        k = int(self.yaw.value)
        yaw_index = None if k < 0 else k
        visible = self.heat.visible
        self.heat = self._add_floor_image(
            "/floor/heatmap", self.content.heat_layer(yaw_index), HEATMAP_LIFT_M
        )
        self.heat.visible = visible
        self.yaw_md.content = (
            "best over the yaws"
            if yaw_index is None
            else f"yaw {math.degrees(float(self.content.scores.yaw_rad[k])):.1f} deg"
        )

    @staticmethod
    def set_camera(client, view: CameraView) -> None:
        with client.atomic():
            client.camera.fov = view.fov_rad
            client.camera.up_direction = view.up
            client.camera.position = view.position
            client.camera.look_at = view.look_at

    def _on_click(self, event) -> None:
        xy = floor_point(event.ray_origin, event.ray_direction, self.content.floor_z)
        if xy is None:
            return
        self.x_in.value, self.y_in.value = xy
        self.query("grid")

    def query(self, method: str) -> PoseView | None:
        """Answer the pose query in the GUI's X, Y and radius; draw and describe the result."""
        near = (float(self.x_in.value), float(self.y_in.value))
        radius = float(self.r_in.value)
        head = f"Query near ({near[0]:.3f}, {near[1]:.3f}) m, radius {radius:.2f} m"
        with self._lock:
            t0 = time.perf_counter()
            try:
                if method == "pso" and self._scorer is None:
                    from ..score import PoseScorer

                    cfg = self.content.config
                    self._scorer = PoseScorer(
                        self.content.walls, self.content.reach, cfg.score, cfg.projector
                    )
                result = find_pose(self.content, near, radius, method, self._scorer)
                view = pose_view(self.content, result, self.image_rgb)
            except ProjscoreError as err:
                self.pose_md.content = f"{head}\n\n{err}"
                return None
            self.pose = view
            self.draw_pose(view)
        plan = view.plan
        self.pose_md.content = (
            f"{head}\n\n**Best pose** {view.summary()}\n\n"
            f"pan {math.degrees(plan.pan_rad):.1f} deg, tilt {math.degrees(plan.tilt_rad):.1f} deg, "
            f"{result.diagonal_m:.2f} m diagonal, {plan.mm_per_px:.2f} mm/px "
            f"({(time.perf_counter() - t0) * 1000:.0f} ms)"
        )
        return view


def start_server(host: str = "127.0.0.1", port: int = 8080) -> viser.ViserServer:
    """A quiet viser server on ``host:port``; a port in use is a one-line :class:`ProjscoreError`.

    viser moves on to the next free port when the one asked for is taken; that is refused here, so
    the URL a user was given is the one served (``port=0`` asks for any free port).
    """
    taken = ProjscoreError(
        f"cannot serve on {host}:{port}: the port is taken (choose another --port, or 0 for any free one)"
    )
    if port != 0:
        with socket.socket(socket.AF_INET6 if ":" in host else socket.AF_INET) as probe:
            probe.setsockopt(socket.SOL_SOCKET, socket.SO_REUSEADDR, 1)  # as servers bind: TIME_WAIT is free
            try:
                probe.bind((host, port))
            except OSError as err:
                raise (
                    taken
                    if err.errno == errno.EADDRINUSE
                    else ProjscoreError(f"cannot serve on {host}:{port}: {err.strerror or err}")
                ) from None
    try:
        server = viser.ViserServer(host=host, port=port, verbose=False)
    except OSError as err:
        raise ProjscoreError(f"cannot serve on {host}:{port}: {err.strerror or err}") from None
    if port != 0 and server.get_port() != port:
        server.stop()
        raise taken
    return server
