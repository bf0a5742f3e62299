"""The MuJoCo plant: joint servos, scripted plate motion and the two cameras.

Rendering follows DESIGN §3: one ``mujoco.Renderer`` per plant, created lazily in the thread
that first calls :meth:`Plant.render` and closed by :meth:`Plant.close` from that same thread
(EGL contexts are thread-bound).
"""

from __future__ import annotations

from .scene import (  # first: it chooses the GL backend before mujoco loads
    MARK_GROUPS,
    PLATE_CORNERS,
    SceneError,
    load_scene,
    resolve_scene,
)

# isort: split

import os
import threading
from typing import Any

import cv2
import mujoco
import numpy as np
from numpy.typing import ArrayLike, NDArray

from .camera import intrinsics_from_fovy, project, world_to_camera
from .kinematics import CAMERAS, Kinematics
from .marks import LAYOUTS, mark_radii, plate_marks

__all__ = ["MOTIONS", "Plant", "SceneError", "load_scene", "min_jerk", "resolve_scene"]

Array = NDArray[np.float64]

#: Scripted plate motions: joint offsets reached along one minimum-jerk profile of ``dur`` s.
#: The vertical step is the paper's: +120 mm, and, as there ("the orientation of the object
#: changed slightly", reference [2.8, 0, -1.8]°), a -1.8° turn of the plate about the
#: vertical, the part of that change a SCARA object arm can make. It is what excites the
#: slow direction of J that sets the settle time.
MOTIONS: dict[str, tuple[tuple[tuple[str, float], ...], float]] = {
    "vertical-step": ((("obj_z", 0.120), ("obj_r", np.radians(-1.8))), 0.5),
    "rotation-step": ((("obj_r", np.radians(10.0)),), 0.5),
}

#: Camera-joint velocity limits by joint type.
HINGE_VELOCITY_LIMIT = 2.0  # rad/s
SLIDE_VELOCITY_LIMIT = 0.3  # m/s


def min_jerk(tau: ArrayLike) -> tuple[Any, Any]:
    """The minimum-jerk profile s(τ) and ds/dτ on τ ∈ [0, 1] (clamped outside).

    Scalars give floats, arrays give arrays.
    """
    t = np.clip(np.asarray(tau, dtype=float), 0.0, 1.0)
    s, ds = t**3 * (10 - 15 * t + 6 * t**2), 30 * t**2 * (1 - t) ** 2
    return (float(s), float(ds)) if t.ndim == 0 else (s, ds)


class Plant:
    """MuJoCo model and data with position servos, scripted plate motion and stereo cameras."""

    def __init__(
        self,
        scene: str | os.PathLike = "dual_arm",
        width: int = 320,
        height: int = 240,
        antialias: bool = False,
    ):
        self.model, self.scene_path = load_scene(scene)
        try:
            self.kin = Kinematics(self.scene_path)
        except Exception as exc:
            raise SceneError(f"Pinocchio cannot use scene {self.scene_path}: {exc}") from exc
        m = self.model
        if width > m.vis.global_.offwidth or height > m.vis.global_.offheight:
            m.vis.global_.offwidth = max(width, m.vis.global_.offwidth)
            m.vis.global_.offheight = max(height, m.vis.global_.offheight)
        m.vis.quality.offsamples = 4 if antialias else 0
        self.antialias = antialias
        self.data = mujoco.MjData(m)
        self.width, self.height = int(width), int(height)
        self.dt = float(m.opt.timestep)

        fovy = {
            float(m.cam_fovy[mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_CAMERA, c)]) for c in CAMERAS
        }
        if len(fovy) != 1:
            raise SceneError(f"scene {self.scene_path}: the two cameras differ in fovy {fovy}")
        self.fovy = fovy.pop()
        self.K = intrinsics_from_fovy(self.fovy, self.width, self.height)

        self.joint_names = self.kin.joint_names
        self.camera_joints = self.kin.camera_joints
        self.object_joints = self.kin.object_joints
        self.cam_idx = self.kin.cam_idx
        self.obj_idx = self.kin.obj_idx
        self.lower = m.jnt_range[:, 0].copy()
        self.upper = m.jnt_range[:, 1].copy()
        self.q_nominal = self.kin.q_nominal.copy()
        slide = m.jnt_type == mujoco.mjtJoint.mjJNT_SLIDE
        self.joint_velocity_limits = np.where(slide, SLIDE_VELOCITY_LIMIT, HINGE_VELOCITY_LIMIT)
        self.velocity_limits = self.joint_velocity_limits[self.cam_idx].copy()

        # actuator i drives joint i (checked); velocity feed-forward kv/kp added to the ctrl
        self._act = np.array(
            [mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_ACTUATOR, j) for j in self.joint_names]
        )
        if (self._act < 0).any() or list(m.actuator_trnid[self._act, 0]) != list(range(m.njnt)):
            raise SceneError(f"scene {self.scene_path}: need one actuator per joint, same name")
        kp = m.actuator_gainprm[self._act, 0]
        kv = -m.actuator_biasprm[self._act, 2]
        # kv/kp cancels the servo lag on a ramp; -dt because the force is computed from q at
        # the start of the substep whose end the new reference names
        self._ff = np.where(kp > 0, kv / np.where(kp > 0, kp, 1.0), 0.0) - self.dt

        self._site = {c: mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_SITE, f"{c}_cv") for c in CAMERAS}
        self._plate_site = mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_SITE, "plate")

        self._ref = np.zeros(m.nq)
        self._ref_vel = np.zeros(m.nq)
        self._motion: tuple[tuple[tuple[int, float, float], ...], float, float] | None = None
        self.motion_kind: str | None = None
        self._renderer: mujoco.Renderer | None = None
        self._render_thread: int | None = None
        self._opt = mujoco.MjvOption()
        self.layout = 5
        self.set_layout(5)
        self.reset(self.q_nominal)

    # ------------------------------------------------------------------ state
    @property
    def time(self) -> float:
        return float(self.data.time)

    @property
    def q(self) -> Array:
        return self.data.qpos.copy()

    @property
    def q_cam(self) -> Array:
        return self.data.qpos[self.cam_idx].copy()

    @property
    def ref(self) -> Array:
        return self._ref.copy()

    def reset(self, q: ArrayLike | None = None, time: float | None = None) -> None:
        """Put the robot at q (default nominal) at rest, servo references = q.

        Time goes on unless ``time`` is given.
        """
        q = self.q_nominal if q is None else np.asarray(q, dtype=float)
        if q.shape != (self.model.nq,):
            raise ValueError(f"q must have shape ({self.model.nq},), got {q.shape}")
        q = np.clip(q, self.lower, self.upper)
        self.data.qpos[:] = q
        self.data.qvel[:] = 0.0
        self.data.act[:] = 0.0
        self._ref[:] = q
        self._ref_vel[:] = 0.0
        self._motion = None
        self.motion_kind = None
        if time is not None:
            self.data.time = float(time)
        self._apply_ctrl()
        mujoco.mj_forward(self.model, self.data)

    def _apply_ctrl(self) -> None:
        self.data.ctrl[self._act] = self._ref + self._ff * self._ref_vel

    # ------------------------------------------------------------------ motion
    def start_motion(
        self, kind: str | None, t0: float | None = None, reverse: bool = False
    ) -> None:
        """Start a scripted plate motion ("vertical-step", "rotation-step"), or None to stop.

        The step is relative to the current object reference (see MOTIONS), along a
        minimum-jerk profile starting at t0 (default: now); ``reverse`` steps back.
        """
        if kind is None:
            self._motion = None
            self.motion_kind = None
            self._ref_vel[self.obj_idx] = 0.0
            return
        if kind not in MOTIONS:
            raise ValueError(f"unknown motion {kind!r}; choose from {sorted(MOTIONS)} or None")
        offsets, dur = MOTIONS[kind]
        parts = []
        for joint, amp in offsets:
            amp = -amp if reverse else amp
            if joint not in self.joint_names:
                raise ValueError(f"scene {self.scene_path.name} has no joint {joint!r} for {kind}")
            i = self.joint_names.index(joint)
            start = float(self._ref[i])
            if not self.lower[i] - 1e-9 <= start + amp <= self.upper[i] + 1e-9:
                raise ValueError(
                    f"{kind}: {joint} at {start:.3f} + {amp:.3f} leaves its range "
                    f"[{self.lower[i]:.3f}, {self.upper[i]:.3f}]; reset the plant first"
                )
            parts.append((i, start, amp))
        self._motion = (tuple(parts), dur, self.time if t0 is None else float(t0))
        self.motion_kind = kind

    @property
    def motion_done(self) -> bool:
        if self._motion is None:
            return True
        _, dur, t0 = self._motion
        return self.time >= t0 + dur

    def _object_refs(self, t: NDArray[np.float64]) -> None:
        """Object references at the substep times ``t`` into ``self._sub_ref`` / ``_sub_vel``."""
        if self._motion is None:
            return
        parts, dur, t0 = self._motion
        tau, dtau = min_jerk((t - t0) / dur)
        for i, start, amp in parts:
            self._sub_ref[:, i] = start + amp * tau
            self._sub_vel[:, i] = amp * dtau / dur

    # ------------------------------------------------------------------ stepping
    def step(self, qdot_cam: ArrayLike, period: float) -> None:
        """Integrate a camera-joint velocity command for ``period`` seconds of physics.

        The command is clamped to the velocity limits and integrated into the servo
        references at every 1 kHz substep; references stay within the joint limits. The
        servos also get velocity feed-forward (kv/kp·q̇_ref) so a ramp is tracked without lag.
        The references of all substeps are computed at once; only mj_step runs per substep.
        """
        qdot = np.asarray(qdot_cam, dtype=float)
        if qdot.shape != (len(self.cam_idx),):
            raise ValueError(f"qdot_cam must have shape ({len(self.cam_idx)},), got {qdot.shape}")
        if not np.isfinite(qdot).all():
            raise ValueError(f"qdot_cam is not finite: {qdot}")
        qdot = np.clip(qdot, -self.velocity_limits, self.velocity_limits)
        n_sub = max(1, round(period / self.dt))
        ci = self.cam_idx
        k = np.arange(1, n_sub + 1, dtype=float)
        raw = self._ref[ci] + np.outer(k * self.dt, qdot)
        cam_ref = np.clip(raw, self.lower[ci], self.upper[ci])
        self._sub_ref = np.tile(self._ref, (n_sub, 1))
        self._sub_vel = np.tile(self._ref_vel, (n_sub, 1))
        self._sub_ref[:, ci] = cam_ref
        self._sub_vel[:, ci] = np.where(cam_ref == raw, qdot, 0.0)
        self._object_refs(self.data.time + k * self.dt)
        ctrl = self._sub_ref + self._ff * self._sub_vel
        m, d, act = self.model, self.data, self._act
        for row in ctrl:
            d.ctrl[act] = row
            mujoco.mj_step(m, d)
        self._ref[:] = self._sub_ref[-1]
        self._ref_vel[:] = self._sub_vel[-1]
        self._ref_vel[ci] = 0.0

    # ------------------------------------------------------------------ marks
    def set_layout(self, n: int) -> None:
        """Show the 3-, 4- or 5-mark plate (geom groups 3/4/5) in rendered images."""
        if n not in LAYOUTS:
            raise ValueError(f"the plate has 3, 4 or 5 marks, got {n!r}")
        self.layout = int(n)
        self._opt.geomgroup[:] = 0
        self._opt.geomgroup[:3] = 1
        for g in MARK_GROUPS[n]:
            self._opt.geomgroup[g] = 1

    @property
    def scene_option(self) -> mujoco.MjvOption:
        """The renderer option (geom groups) of the current layout."""
        return self._opt

    def camera_pose(self, cam: str = "left") -> tuple[Array, Array]:
        """World pose (R_wc, p_wc) of the OpenCV camera frame, from the MuJoCo state."""
        sid = self._site[cam]
        return self.data.site_xmat[sid].reshape(3, 3).copy(), self.data.site_xpos[sid].copy()

    def plate_pose(self) -> tuple[Array, Array]:
        """World pose (R_wp, p_wp) of the plate frame, from the MuJoCo state."""
        sid = self._plate_site
        return self.data.site_xmat[sid].reshape(3, 3).copy(), self.data.site_xpos[sid].copy()

    def true_marks_world(self, n: int | None = None) -> Array:
        n = self.layout if n is None else n
        R, p = self.plate_pose()
        return p + plate_marks(n) @ R.T

    def true_marks_camera(self, n: int | None = None) -> dict[str, Array]:
        """Mark centres (n, 3) in each OpenCV camera frame, from the MuJoCo state."""
        P = self.true_marks_world(n)
        return {c: world_to_camera(P, *self.camera_pose(c)) for c in CAMERAS}

    def true_marks_uv(self, n: int | None = None) -> dict[str, Array]:
        """Exact projections (n, 2) of the mark centres in both images."""
        return {c: project(P, self.K) for c, P in self.true_marks_camera(n).items()}

    # ------------------------------------------------------------------ images
    def render(self) -> tuple[NDArray[np.uint8], NDArray[np.uint8]]:
        """Render (left, right) H×W×3 uint8 images, top row first, of the current layout."""
        me = threading.get_ident()
        if self._renderer is None:
            self._renderer = mujoco.Renderer(self.model, self.height, self.width)
            self._render_thread = me
        elif self._render_thread != me:
            raise RuntimeError(
                "Plant.render() called from a thread other than the one that created the "
                "renderer; under EGL a renderer must stay in its thread"
            )
        out = []
        for cam in CAMERAS:
            self._renderer.update_scene(self.data, camera=cam, scene_option=self._opt)
            out.append(self._renderer.render())
        return out[0], out[1]

    def close(self) -> None:
        """Free the renderer; call from the thread that rendered."""
        if self._renderer is not None:
            if self._render_thread != threading.get_ident():
                raise RuntimeError("Plant.close() must run in the thread that rendered")
            self._renderer.close()
            self._renderer = None
            self._render_thread = None

    def synth_images(
        self,
        uv_left: ArrayLike | None = None,
        uv_right: ArrayLike | None = None,
        visible: dict[str, ArrayLike] | None = None,
        n: int | None = None,
    ) -> tuple[NDArray[np.uint8], NDArray[np.uint8]]:
        """Cheap OpenCV pictures for analytic mode: grey background, white plate, black marks.

        The plate outline and each mark's projected disc come from the MuJoCo state; when
        ``uv_left`` / ``uv_right`` are given (e.g. with noise) each disc is drawn centred
        there instead. ``visible[cam]`` (n,) bools hide marks. No GL needed.
        """
        n = (
            (len(np.atleast_2d(uv_left)) if uv_left is not None else self.layout)
            if n is None
            else n
        )
        uv_given = {"left": uv_left, "right": uv_right}
        R_p, p_p = self.plate_pose()
        corners_w = p_p + PLATE_CORNERS @ R_p.T
        marks = plate_marks(n)
        radii = mark_radii(n)
        ang = np.linspace(0.0, 2 * np.pi, 24, endpoint=False)
        circle = np.stack([np.cos(ang), np.sin(ang), np.zeros_like(ang)], axis=1)
        # disc outlines in the world: (n, 24, 3)
        discs_w = p_p + (marks[:, None, :] + radii[:, None, None] * circle[None]) @ R_p.T
        centres_w = p_p + marks @ R_p.T
        out = []
        shift = 4
        scale = float(1 << shift)
        for cam in CAMERAS:
            R_c, p_c = self.camera_pose(cam)
            img = np.full((self.height, self.width, 3), 70, np.uint8)
            pc = world_to_camera(corners_w, R_c, p_c)
            if (pc[:, 2] > 0.01).all():
                poly = np.round(project(pc, self.K) * scale).astype(np.int32)
                cv2.fillPoly(img, [poly], (205, 205, 205), cv2.LINE_AA, shift)
            c_cam = world_to_camera(centres_w, R_c, p_c)
            uv_c = project(c_cam, self.K)
            given = uv_given[cam]
            offs = np.zeros((n, 2)) if given is None else np.asarray(given, float) - uv_c
            vis = np.ones(n, bool) if visible is None else np.asarray(visible[cam], bool)
            order = np.argsort(-c_cam[:, 2])  # far first, so the raised centre mark is on top
            for i in order:
                if not vis[i] or c_cam[i, 2] <= 0.01 or not np.isfinite(offs[i]).all():
                    continue
                d_px = project(world_to_camera(discs_w[i], R_c, p_c), self.K)
                # OpenCV's anti-aliased fill grows a shape by about half a pixel: pull the
                # outline in by that so the drawn disc keeps its true area
                rad = d_px - uv_c[i]
                rad *= np.clip(1.0 - 0.5 / np.maximum(np.linalg.norm(rad, axis=1), 1e-9), 0, 1)[
                    :, None
                ]
                poly = np.round((uv_c[i] + rad + offs[i]) * scale).astype(np.int32)
                cv2.fillPoly(img, [poly], (0, 0, 0), cv2.LINE_AA, shift)
            out.append(img)
        return out[0], out[1]
