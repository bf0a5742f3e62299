"""Robot kinematics with Pinocchio, built from the same MJCF file that MuJoCo simulates.

q is always the FULL joint vector in MuJoCo qpos order (camera-arm joints first, then the
object joints); the index arrays ``cam_idx`` / ``obj_idx`` pick the two arms out of it.
Camera frames are the ``left_cv`` / ``right_cv`` sites, which the scenes place in the OpenCV
convention (x right, y down, z forward), so a LOCAL frame Jacobian of a site is directly the
camera twist (v, ω) in OpenCV axes (DESIGN §3).

This module does not import MuJoCo (plant.py must choose MUJOCO_GL before MuJoCo loads).
"""

from __future__ import annotations

import xml.etree.ElementTree as ET
from pathlib import Path

import numpy as np
import pinocchio as pin
from numpy.typing import ArrayLike, NDArray

from .camera import look_at
from .marks import plate_marks

Array = NDArray[np.float64]

CAMERAS = ("left", "right")


def _mjcf_joints_and_key(path: Path) -> tuple[list[str], dict[str, Array]]:
    """Joint names in document order (= MuJoCo qpos order for 1-DOF joints) and keyframes."""
    root = ET.parse(path).getroot()
    names = [j.get("name") for j in root.iter("joint")]
    keys = {}
    for key in root.iter("key"):
        if key.get("qpos") is not None:
            keys[key.get("name", "")] = np.array(key.get("qpos").split(), dtype=float)
    return names, keys


class Kinematics:
    """Forward kinematics, camera-frame Jacobians and camera IK for a vsdemo scene."""

    def __init__(self, scene_path: str | Path):
        path = Path(scene_path)
        self.path = path
        self.model = pin.buildModelFromMJCF(str(path))
        self.data = self.model.createData()
        self._fk_q: Array | None = None
        self._extrinsics: tuple[Array, Array] | None = None
        m = self.model
        self.nq = m.nq
        self.nv = m.nv
        self.joint_names: list[str] = list(m.names)[1:]
        mj_names, keys = _mjcf_joints_and_key(path)
        # Pinocchio's q must be MuJoCo's qpos: same joints, same order, one coordinate each.
        if mj_names != self.joint_names or m.nq != len(mj_names) or m.nv != m.nq:
            raise ValueError(
                f"{path}: Pinocchio joint order {self.joint_names} (nq={m.nq}) differs from "
                f"the MJCF qpos order {mj_names}"
            )
        for j in range(1, m.njoints):
            if not (m.idx_qs[j] == j - 1 and m.nqs[j] == 1 and m.idx_vs[j] == j - 1):
                raise ValueError(f"{path}: joint {j} is not a 1-DOF joint in qpos order")
        self.camera_joints = [n for n in self.joint_names if n.startswith("cam_")]
        self.object_joints = [n for n in self.joint_names if n.startswith("obj_")]
        self.cam_idx = np.array([self.joint_names.index(n) for n in self.camera_joints])
        self.obj_idx = np.array([self.joint_names.index(n) for n in self.object_joints])
        self.lower = np.array(m.lowerPositionLimit, dtype=float)
        self.upper = np.array(m.upperPositionLimit, dtype=float)
        self.q_nominal: Array = keys.get("nominal", np.zeros(self.nq)).copy()
        self._site = {cam: m.getFrameId(f"{cam}_cv", pin.FrameType.OP_FRAME) for cam in CAMERAS}
        self._plate = m.getFrameId("plate", pin.FrameType.OP_FRAME)
        for name, fid in [*self._site.items(), ("plate", self._plate)]:
            if fid >= len(m.frames):
                raise ValueError(f"{path}: no site for frame {name!r}")

    # ------------------------------------------------------------------ helpers
    def _q(self, q: ArrayLike) -> Array:
        q = np.asarray(q, dtype=float)
        if q.shape != (self.nq,):
            raise ValueError(f"q must have shape ({self.nq},), got {q.shape}")
        return q

    def _frame(self, q: ArrayLike, fid: int) -> pin.SE3:
        q = self._q(q)
        # The loop asks for several frames at one q: run forward kinematics once per q.
        if self._fk_q is None or not np.array_equal(q, self._fk_q):
            pin.framesForwardKinematics(self.model, self.data, q)
            self._fk_q = q.copy()
        return self.data.oMf[fid]

    def full_q(self, q_cam: ArrayLike | None = None, q_obj: ArrayLike | None = None) -> Array:
        """A full q from the nominal one with the camera and/or object joints replaced."""
        q = self.q_nominal.copy()
        if q_cam is not None:
            q[self.cam_idx] = q_cam
        if q_obj is not None:
            q[self.obj_idx] = q_obj
        return q

    # ------------------------------------------------------------------ poses
    def camera_pose(self, q: ArrayLike, cam: str = "left") -> tuple[Array, Array]:
        """World pose (R_wc, p_wc) of the OpenCV camera frame ``cam`` ("left"/"right")."""
        M = self._frame(q, self._site[cam])
        return M.rotation.copy(), M.translation.copy()

    def camera_jacobian(self, q: ArrayLike, cam: str = "left") -> Array:
        """(6, n_cam) camera twist (v, ω) in its own OpenCV axes per camera-joint velocity."""
        self._fk_q = None  # computeFrameJacobian rewrites the placements in data
        J = pin.computeFrameJacobian(
            self.model, self.data, self._q(q), self._site[cam], pin.ReferenceFrame.LOCAL
        )
        return J[:, self.cam_idx].copy()

    def stereo_extrinsics(self, q: ArrayLike | None = None) -> tuple[Array, Array]:
        """Pose (R_lr, p_lr) of the right camera in the left camera frame.

        The rig is rigid, so without q the pose at the nominal q is computed once and reused.
        """
        if q is None:
            if self._extrinsics is None:
                self._extrinsics = self.stereo_extrinsics(self.q_nominal)
            return self._extrinsics
        Rl, pl = self.camera_pose(q, "left")
        Rr, pr = self.camera_pose(q, "right")
        return Rl.T @ Rr, Rl.T @ (pr - pl)

    def plate_pose(self, q: ArrayLike) -> tuple[Array, Array]:
        """World pose (R_wp, p_wp) of the plate frame (origin on the mark plane, z to camera)."""
        M = self._frame(q, self._plate)
        return M.rotation.copy(), M.translation.copy()

    def marks_world(self, q: ArrayLike, n: int) -> Array:
        """World positions (n, 3) of the n-mark layout on the plate."""
        R, p = self.plate_pose(q)
        return p + plate_marks(n) @ R.T

    # ------------------------------------------------------------------ IK
    def ik_camera(
        self,
        R_target: ArrayLike,
        p_target: ArrayLike,
        q_init: ArrayLike,
        cam: str = "left",
        iters: int = 100,
        damping: float = 1e-10,
        tol: float = 1e-12,
    ) -> tuple[Array, float]:
        """Damped Gauss-Newton on the camera frame pose over the camera joints only.

        Joints are clipped to their limits each step; the object joints keep q_init's
        values. Returns (q, residual) with residual the norm of the 6-D pose error
        log6(M(q)^-1 M_target) (metres and radians mixed): a SCARA reaches position plus yaw
        only, so a residual far from zero means the target is unreachable.
        """
        M_t = pin.SE3(np.asarray(R_target, dtype=float), np.asarray(p_target, dtype=float))
        q = self._q(q_init).copy()
        idx = self.cam_idx
        fid = self._site[cam]
        lo, hi = self.lower[idx], self.upper[idx]
        residual = np.inf
        for _ in range(iters):
            M = self._frame(q, fid)
            iMd = M.actInv(M_t)
            err = pin.log6(iMd).vector
            residual = float(np.linalg.norm(err))
            if residual < tol:
                break
            self._fk_q = None
            J = pin.computeFrameJacobian(self.model, self.data, q, fid, pin.ReferenceFrame.LOCAL)
            J = pin.Jlog6(iMd.inverse()) @ J[:, idx]
            # err(q + dq) ≈ err - J dq: solve the damped normal equations for dq.
            H = J.T @ J + damping * np.eye(len(idx))
            dq = np.linalg.solve(H, J.T @ err)
            step = np.linalg.norm(dq)
            if step > 0.5:  # keep far-away starts from jumping branches
                dq *= 0.5 / step
            q[idx] = np.clip(q[idx] + dq, lo, hi)
        else:
            M = self._frame(q, fid)
            residual = float(np.linalg.norm(pin.log6(M.actInv(M_t)).vector))
        return q, residual

    def nominal_camera_target(
        self, q_obj_config: ArrayLike | None = None, tilt_deg: float = 0.0, distance: float = 1.0
    ) -> tuple[Array, Array]:
        """The LEFT camera pose for a viewing angle ``tilt_deg`` at ``distance`` from the plate.

        Its centre is plate_centre - distance·(cos a, sin a, 0) with a = tilt in the world
        frame, i.e. it orbits the plate-site centre about the vertical; its optical axis points
        at the plate centre, x right and y down with world up. For the nominal plate (normal
        along world -x) a is the viewing angle off the plate normal.

        ``q_obj_config`` is the object joints' values, or a full q, or None for nominal.
        """
        if q_obj_config is None:
            q = self.q_nominal
        else:
            qo = np.asarray(q_obj_config, dtype=float)
            q = qo if qo.shape == (self.nq,) else self.full_q(q_obj=qo)
        _, c = self.plate_pose(q)
        a = np.radians(tilt_deg)
        eye = c - distance * np.array([np.cos(a), np.sin(a), 0.0])
        return look_at(eye, c), eye
