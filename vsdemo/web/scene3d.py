"""The 3D view: the robot mirrored from MuJoCo, the plate and its marks, both camera frustums
with their live images, the goal pose as a ghost, and the singular cylinder (Fig. 2).

The robot comes from mjviser, which converts the MJCF geoms to batched meshes once and then
only moves them. It gets its own copy of the model (it writes ``model.vis``) and this module
keeps its own ``MjData``, whose qpos is set from ``Telemetry.q`` before ``mj_kinematics``:
the loop's model and data are never touched.

Every node is created once in ``__init__``; ``update`` only moves nodes and toggles
``visible`` (DESIGN §3: removals pile up in viser's message buffer).
"""

from __future__ import annotations

import copy
import math
from typing import Any

import cv2
import mujoco
import numpy as np
import viser
import viser.transforms as vtf
from numpy.typing import NDArray

from ..marks import LAYOUTS, mark_radii, plate_marks
from ..overlay import MARK_COLORS
from ..telemetry import Pose, Telemetry
from .lessons import CYLINDER_RADIUS_M

CAMS = ("left", "right")
#: |distance| of the left camera centre to the cylinder surface that lights it up, mm.
NEAR_CYLINDER_MM = 5.0
CYLINDER_COLOR = (69, 123, 235)
CYLINDER_HOT_COLOR = (214, 40, 40)
FRUSTUM_COLORS = {"left": (214, 40, 40), "right": (40, 90, 214)}
GHOST_COLOR = (150, 150, 150)


def tube(radius: float, z0: float, z1: float, sections: int = 96) -> tuple[NDArray, NDArray]:
    """An open cylinder (no caps) along z: vertices (2·sections, 3) and faces (2·sections, 3)."""
    a = np.linspace(0.0, 2 * math.pi, sections, endpoint=False)
    ring = np.stack([radius * np.cos(a), radius * np.sin(a)], axis=1)
    verts = np.vstack(
        [
            np.column_stack([ring, np.full(sections, z0)]),
            np.column_stack([ring, np.full(sections, z1)]),
        ]
    ).astype(np.float32)
    i = np.arange(sections)
    j = (i + 1) % sections
    faces = np.vstack(
        [np.stack([i, j, i + sections], 1), np.stack([j, j + sections, i + sections], 1)]
    )
    return verts, faces.astype(np.uint32)


def circle_segments(radius: float, z: float, sections: int = 96) -> NDArray:
    """A circle in the plane at height z as line segments (sections, 2, 3)."""
    a = np.linspace(0.0, 2 * math.pi, sections + 1)
    pts = np.stack([radius * np.cos(a), radius * np.sin(a), np.full_like(a, z)], axis=1)
    return np.stack([pts[:-1], pts[1:]], axis=1).astype(np.float32)


def wxyz(R: NDArray) -> NDArray:
    return vtf.SO3.from_matrix(np.asarray(R, dtype=float)).wxyz


def _fovy_rad(model: mujoco.MjModel, cam: str, default_deg: float = 26.0) -> float:
    try:
        return math.radians(float(model.cam_fovy[model.camera(cam).id]))
    except (KeyError, IndexError):
        return math.radians(default_deg)


class Scene3D:
    """All 3D nodes of one session."""

    def __init__(
        self,
        server: viser.ViserServer,
        model: mujoco.MjModel,
        *,
        marks: int = 5,
        image_shape: tuple[int, int] = (240, 320),
        use_mjviser: bool = True,
    ) -> None:
        self.server = server
        scene = server.scene
        self._model = copy.copy(model)  # mjviser writes model.vis.*; keep the loop's intact
        self._data = mujoco.MjData(self._model)
        self._q: NDArray | None = None
        self.robot: Any = None
        if use_mjviser:
            from mjviser import ViserMujocoScene

            self.robot = ViserMujocoScene(server, self._model, num_envs=1)
            # Keep world coordinates: the tracking offset would shift the robot away from
            # the frustums, marks and cylinder drawn here in world frame.
            self.robot.camera_tracking_enabled = False

        scene.set_up_direction("+z")
        self.world_axes = scene.add_frame("/world_axes", axes_length=0.25, axes_radius=0.006)

        # Plate frame: the marks and the cylinder are its children, so one pose moves all.
        self.plate = scene.add_frame("/plate", show_axes=False)
        self.plate_axes = scene.add_frame(
            "/plate/axes", axes_length=0.08, axes_radius=0.003, visible=True
        )
        self.mark_nodes: dict[int, list[Any]] = {}
        for n in LAYOUTS:
            nodes = []
            for i, (P, r) in enumerate(zip(plate_marks(n), mark_radii(n), strict=True)):
                nodes.append(
                    scene.add_cylinder(
                        f"/plate/marks{n}/m{i}",
                        radius=float(r),
                        height=0.002,
                        color=MARK_COLORS[i],
                        position=P + np.array([0.0, 0.0, 0.0012]),
                        cast_shadow=False,
                        visible=(n == marks),
                    )
                )
            self.mark_nodes[n] = nodes
        self.post = scene.add_cylinder(
            "/plate/marks5/post",
            radius=0.004,
            height=0.058,
            color=(200, 200, 200),
            position=(0.0, 0.0, 0.029),
            visible=(marks == 5),
        )
        self._marks = marks

        # The singular cylinder (Fig. 2): a static tube along the plate normal through the
        # circumcentre, plus a red twin shown when the camera centre is within 5 mm of it.
        verts, faces = tube(CYLINDER_RADIUS_M, -0.02, 1.45)
        self.cylinder = scene.add_mesh_simple(
            "/plate/cylinder",
            verts,
            faces,
            color=CYLINDER_COLOR,
            opacity=0.16,
            side="double",
            cast_shadow=False,
            receive_shadow=False,
            visible=(marks == 3),
        )
        self.cylinder_hot = scene.add_mesh_simple(
            "/plate/cylinder_hot",
            verts,
            faces,
            color=CYLINDER_HOT_COLOR,
            opacity=0.38,
            side="double",
            cast_shadow=False,
            receive_shadow=False,
            visible=False,
        )
        self.cylinder_ring = scene.add_line_segments(
            "/plate/cylinder_ring",
            circle_segments(CYLINDER_RADIUS_M, 0.001),
            colors=CYLINDER_COLOR,
            thickness=0.0015,
            visible=(marks == 3),
        )

        # Cameras: live frustums (OpenCV convention, as viser's frustums are), goal ghosts.
        h, w = image_shape
        blank = np.full((h, w, 3), 90, np.uint8)
        self.frustums: dict[str, Any] = {}
        self.ghosts: dict[str, Any] = {}
        for cam in CAMS:
            fov = _fovy_rad(model, cam)
            self.frustums[cam] = scene.add_camera_frustum(
                f"/cameras/{cam}",
                fov=fov,
                aspect=w / h,
                scale=0.10,
                thickness=0.003,
                color=FRUSTUM_COLORS[cam],
                image=blank,
                format="jpeg",
                jpeg_quality=75,
                cast_shadow=False,
            )
            self.ghosts[cam] = scene.add_camera_frustum(
                f"/goal/{cam}",
                fov=fov,
                aspect=w / h,
                scale=0.10,
                thickness=0.0015,
                color=GHOST_COLOR,
                cast_shadow=False,
            )
        self.goal_axes = scene.add_frame("/goal/left/axes", axes_length=0.06, axes_radius=0.002)
        # Lines of sight from the left camera centre to each mark.
        self.rays = scene.add_line_segments(
            "/rays",
            np.zeros((5, 2, 3), np.float32),
            colors=np.repeat(np.array(MARK_COLORS, np.uint8)[:, None, :], 2, axis=1),
            thickness=0.0015,
        )
        self.near = False
        self._poses: dict[int, Pose] = {}
        self._rays: NDArray | None = None
        self.set_view()

    # ------------------------------------------------------------------ updates
    def set_view(self) -> None:
        """Aim the initial (and "reset view") viewer camera at the servo scene: from the side,
        a little above, between the stereo head and the plate, at the model's nominal pose.

        Done before any client connects: viser applies it to clients that connect later.
        """
        m, d = self._model, mujoco.MjData(self._model)
        if m.nkey > 0:
            mujoco.mj_resetDataKeyframe(m, d, 0)
        mujoco.mj_kinematics(m, d)
        try:
            cam = d.cam_xpos[m.camera("left").id].copy()
            plate = d.xpos[m.body("plate").id].copy()
        except KeyError:
            centre, extent = np.asarray(m.stat.center), float(m.stat.extent)
            self.server.initial_camera.position = tuple(centre + extent * np.array([0, -1.5, 0.8]))
            self.server.initial_camera.look_at = tuple(centre)
            return
        # From the side the camera arm does not reach into (its links swing toward the
        # camera's right), a little above and toward the camera: the plate's face, the
        # frustums and the cylinder between them are all in view.
        axis = plate - cam
        dist = float(np.linalg.norm(axis))
        fwd = axis / (dist + 1e-12)
        side = np.cross([0.0, 0.0, 1.0], fwd)  # the camera's left, in the world
        side /= np.linalg.norm(side) + 1e-12
        if m.njnt > 0 and "cam_link2" in [m.body(i).name for i in range(m.nbody)]:
            elbow = d.xpos[m.body("cam_link2").id]
            if (elbow - cam) @ side > 0:  # the arm is on that side: look from the other
                side = -side
        look = 0.62 * plate + 0.38 * cam
        eye = look + 0.9 * dist * side + 0.25 * dist * fwd + np.array([0.0, 0.0, 0.45 * dist])
        self.server.initial_camera.position = tuple(eye)
        self.server.initial_camera.look_at = tuple(look)

    def _set_marks(self, n: int) -> None:
        if n == self._marks:
            return
        for k, nodes in self.mark_nodes.items():
            for node in nodes:
                node.visible = k == n
        self.post.visible = n == 5
        self.cylinder_ring.visible = n == 3
        self._marks = n

    def update_pose(self, snap: Telemetry) -> None:
        """Move everything to ``snap`` (no images). Call inside ``server.atomic()``."""
        q = np.asarray(snap.q, float)
        if self.robot is not None and (self._q is None or _moved(q, self._q)):
            n = min(len(q), self._model.nq)
            self._data.qpos[:n] = q[:n]
            mujoco.mj_kinematics(self._model, self._data)
            self.robot.update_from_mjdata(self._data)
            self._q = q.copy()

        n = int(snap.params.marks)
        self._set_marks(n)
        self._place(self.plate, snap.plate)

        near = n == 3 and abs(snap.cylinder_distance_mm) < NEAR_CYLINDER_MM
        self.cylinder.visible = n == 3 and not near
        self.cylinder_hot.visible = near
        self.near = near

        for cam in CAMS:
            self._place(self.frustums[cam], snap.cameras[cam])
            self._place(self.ghosts[cam], snap.camera_desired[cam])

        c = snap.cameras["left"].p
        pts = np.zeros((5, 2, 3), np.float32)
        vis = snap.visible.get("left", np.ones(n, bool))
        for i, P in enumerate(np.asarray(snap.marks_world)[:5]):
            if i < len(vis) and vis[i]:
                pts[i, 0], pts[i, 1] = c, P
            else:
                pts[i, 0] = pts[i, 1] = c
        if self._rays is None or _moved(pts, self._rays):
            self.rays.points = pts
            self._rays = pts

    def update_images(self, images: dict[str, NDArray[np.uint8]], scale: float = 0.5) -> None:
        """Show the camera images in the frustums, at ``scale`` of their size: a frustum is
        small on screen, and every byte goes to every client."""
        for cam in CAMS:
            img = images.get(cam)
            if img is not None:
                if scale != 1.0:
                    h, w = img.shape[:2]
                    size = (max(1, round(w * scale)), max(1, round(h * scale)))
                    img = cv2.resize(img, size, interpolation=cv2.INTER_AREA)
                self.frustums[cam].image = img

    def _place(self, node: Any, pose: Pose) -> None:
        """Move ``node`` to ``pose`` unless it is already there: a message that changes
        nothing still goes to every client."""
        last = self._poses.get(id(node))
        if last is not None and not _moved(pose.p, last.p) and not _moved(pose.R, last.R):
            return
        node.position = pose.p
        node.wxyz = wxyz(pose.R)
        self._poses[id(node)] = pose


def _moved(a: NDArray, b: NDArray, tol: float = 1e-6) -> bool:
    """Whether two poses / configurations differ by more than ``tol`` (m, rad) anywhere."""
    a, b = np.asarray(a), np.asarray(b)
    return a.shape != b.shape or bool(np.max(np.abs(a - b), initial=0.0) > tol)
