"""Pinocchio kinematics against MuJoCo, finite differences and the geometry contract."""

from __future__ import annotations

from pathlib import Path

import mujoco
import numpy as np
import pytest

from vsdemo.camera import R_world_cv_from_mujoco
from vsdemo.kinematics import Kinematics
from vsdemo.marks import mark_radii, plate_marks

SCENES = Path(__file__).resolve().parents[1] / "scenes"
SCENE_NAMES = ("dual_arm", "free_camera")


@pytest.fixture(scope="module", params=SCENE_NAMES)
def scene(request):
    path = SCENES / f"{request.param}.xml"
    m = mujoco.MjModel.from_xml_path(str(path))
    return request.param, Kinematics(path), m, mujoco.MjData(m)


def _forward(m, d, q):
    d.qpos[:] = q
    mujoco.mj_forward(m, d)


def _random_qs(kin, rng, count):
    lo, hi = kin.lower.copy(), kin.upper.copy()
    return [rng.uniform(lo, hi) for _ in range(count)]


def test_joint_order_matches_mujoco(scene):
    name, kin, m, _ = scene
    mj = [mujoco.mj_id2name(m, mujoco.mjtObj.mjOBJ_JOINT, i) for i in range(m.njnt)]
    assert kin.joint_names == mj
    assert kin.nq == m.nq == m.nv
    assert list(m.jnt_qposadr) == list(range(m.njnt))
    n_cam = 4 if name == "dual_arm" else 6
    assert kin.camera_joints == mj[:n_cam]
    assert list(kin.cam_idx) == list(range(n_cam))
    assert list(kin.obj_idx) == list(range(n_cam, m.nq))
    np.testing.assert_allclose(kin.lower, m.jnt_range[:, 0])
    np.testing.assert_allclose(kin.upper, m.jnt_range[:, 1])
    # one position actuator per joint, same name, ctrlrange = joint range
    for i, j in enumerate(mj):
        a = mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_ACTUATOR, j)
        assert a == i and m.actuator_trnid[a, 0] == i
        np.testing.assert_allclose(m.actuator_ctrlrange[a], m.jnt_range[i])


def test_jacobian_and_pose_match_mujoco(scene):
    _, kin, m, d = scene
    rng = np.random.default_rng(1)
    for q in [kin.q_nominal, *_random_qs(kin, rng, 12)]:
        _forward(m, d, q)
        for cam in ("left", "right"):
            sid = mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_SITE, f"{cam}_cv")
            R = d.site_xmat[sid].reshape(3, 3)
            jp, jr = np.zeros((3, m.nv)), np.zeros((3, m.nv))
            mujoco.mj_jacSite(m, d, jp, jr, sid)
            J_mj = np.vstack([R.T @ jp, R.T @ jr])[:, kin.cam_idx]
            J_pin = kin.camera_jacobian(q, cam)
            np.testing.assert_allclose(J_pin, J_mj, atol=1e-10, rtol=0)
            R_pin, p_pin = kin.camera_pose(q, cam)
            np.testing.assert_allclose(R_pin, R, atol=1e-10)
            np.testing.assert_allclose(p_pin, d.site_xpos[sid], atol=1e-10)
            # the OpenCV site is the MuJoCo camera turned by D = diag(1, -1, -1)
            cid = mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_CAMERA, cam)
            np.testing.assert_allclose(R, R_world_cv_from_mujoco(d.cam_xmat[cid]), atol=1e-10)
            np.testing.assert_allclose(d.cam_xpos[cid], d.site_xpos[sid], atol=1e-12)
        pid = mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_SITE, "plate")
        R_p, p_p = kin.plate_pose(q)
        np.testing.assert_allclose(R_p, d.site_xmat[pid].reshape(3, 3), atol=1e-10)
        np.testing.assert_allclose(p_p, d.site_xpos[pid], atol=1e-10)


def test_jacobian_finite_difference(scene):
    _, kin, _, _ = scene
    rng = np.random.default_rng(2)
    h = 1e-6
    for q in [kin.q_nominal, *_random_qs(kin, rng, 4)]:
        q = np.clip(q, kin.lower + 2 * h, kin.upper - 2 * h)
        for cam in ("left", "right"):
            R0, _ = kin.camera_pose(q, cam)
            J = kin.camera_jacobian(q, cam)
            for k, i in enumerate(kin.cam_idx):
                dq = np.zeros(kin.nq)
                dq[i] = h
                Rp, pp = kin.camera_pose(q + dq, cam)
                Rm, pm = kin.camera_pose(q - dq, cam)
                v = R0.T @ (pp - pm) / (2 * h)
                W = R0.T @ (Rp - Rm) / (2 * h)
                w = np.array([W[2, 1], W[0, 2], W[1, 0]])
                np.testing.assert_allclose(J[:, k], np.concatenate([v, w]), atol=1e-7)


def test_stereo_head_geometry(scene):
    _, kin, m, _ = scene
    q = kin.q_nominal
    R_l, p_l = kin.camera_pose(q, "left")
    R_r, p_r = kin.camera_pose(q, "right")
    assert np.linalg.norm(p_l - p_r) == pytest.approx(0.120, abs=1e-9)
    # horizontal optical axes, left camera at +y of the head (right camera along its +x)
    assert abs(R_l[2, 2]) < 1e-9 and abs(R_r[2, 2]) < 1e-9
    assert (R_l.T @ (p_r - p_l))[0] > 0.11
    # the toe-in angle between the two optical axes is 2·atan(0.06/1.0)
    ang = np.arccos(np.clip(R_l[:, 2] @ R_r[:, 2], -1, 1))
    assert ang == pytest.approx(2 * np.arctan(0.06), abs=1e-9)
    for cid in range(m.ncam):
        assert m.cam_fovy[cid] == pytest.approx(26.0)


def test_nominal_pose_contract(scene):
    name, kin, m, d = scene
    q = kin.q_nominal
    R_p, c = kin.plate_pose(q)
    # plate x = world -y, y = world +z, z = world -x (toward the camera)
    np.testing.assert_allclose(R_p, np.array([[0, 0, -1], [-1, 0, 0], [0, 1, 0]]), atol=1e-9)
    R_l, p_l = kin.camera_pose(q, "left")
    assert np.linalg.norm(c - p_l) == pytest.approx(1.0, abs=1e-9)
    assert c[2] == pytest.approx(p_l[2], abs=1e-9)  # plate centre at camera height
    np.testing.assert_allclose(R_l[:, 2], [1, 0, 0], atol=1e-9)  # looking along the normal
    z_idx = [kin.joint_names.index("obj_z")]
    if name == "dual_arm":
        z_idx.append(kin.joint_names.index("cam_z"))
    np.testing.assert_allclose(q[z_idx], 0.01)
    # the nominal target at tilt 0 is the nominal pose
    R_t, p_t = kin.nominal_camera_target(q[kin.obj_idx], 0.0, 1.0)
    np.testing.assert_allclose(R_t, R_l, atol=1e-9)
    np.testing.assert_allclose(p_t, p_l, atol=1e-9)
    # mark geoms: front-face centres at plate_marks, radii = mark_radii, 1 mm discs
    _forward(m, d, q)
    layouts = {
        3: [f"mark3_{i}" for i in range(3)],
        4: [f"mark4_{i}" for i in range(4)],
        5: [*(f"mark4_{i}" for i in range(4)), "mark5_4"],
    }
    for n, names in layouts.items():
        P = kin.marks_world(q, n)
        for i, g in enumerate(names):
            gid = mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_GEOM, g)
            face = d.geom_xpos[gid] + d.geom_xmat[gid].reshape(3, 3)[:, 2] * m.geom_size[gid, 1]
            np.testing.assert_allclose(face, P[i], atol=1e-9)
            assert m.geom_size[gid, 0] == pytest.approx(mark_radii(n)[i])
            assert (
                m.geom_contype[gid] == 0 or m.opt.disableflags & mujoco.mjtDisableBit.mjDSBL_CONTACT
            )
    assert plate_marks(5)[4][2] == pytest.approx(0.06)


def test_marks_world_moves_with_plate(scene):
    _, kin, _, _ = scene
    q = kin.q_nominal.copy()
    P0 = kin.marks_world(q, 5)
    q[kin.joint_names.index("obj_z")] += 0.12
    np.testing.assert_allclose(kin.marks_world(q, 5) - P0, np.tile([0, 0, 0.12], (5, 1)), atol=1e-9)


@pytest.mark.parametrize("tilt", [-15.0, -10.0, -4.0, 0.0, 4.0, 10.0, 15.0])
def test_ik_reaches_nominal_targets(scene, tilt):
    name, kin, _, _ = scene
    q0 = kin.q_nominal
    for dz in (0.0, 0.12):  # also with both Z axes raised 120 mm
        q_start = q0.copy()
        q_obj = q0[kin.obj_idx].copy()
        q_obj[kin.object_joints.index("obj_z")] += dz
        q_start[kin.obj_idx] = q_obj
        R_t, p_t = kin.nominal_camera_target(q_obj, tilt, 1.0)
        q, res = kin.ik_camera(R_t, p_t, q_start)
        assert res < 1e-8
        R, p = kin.camera_pose(q)
        np.testing.assert_allclose(p, p_t, atol=1e-8)
        np.testing.assert_allclose(R, R_t, atol=1e-8)
        # the camera centre orbits the plate centre at the viewing angle
        _, c = kin.plate_pose(q)
        off = c - p
        assert np.degrees(np.arctan2(off[1], off[0])) == pytest.approx(tilt, abs=1e-6)
        assert np.all(q >= kin.lower) and np.all(q <= kin.upper)
        np.testing.assert_array_equal(q[kin.obj_idx], q_obj)
        if name == "dual_arm":
            assert abs(np.degrees(q[1])) >= 60.0  # the elbow stays well bent
            assert q[2] == pytest.approx(0.01 + dz, abs=1e-8)


def test_ik_reports_unreachable_target():
    kin = Kinematics(SCENES / "dual_arm.xml")
    R_t, p_t = kin.nominal_camera_target(None, 0.0, 1.0)
    # a pitched camera is outside the SCARA's position-plus-yaw reach
    pitch = np.array([[1, 0, 0], [0, np.cos(0.2), -np.sin(0.2)], [0, np.sin(0.2), np.cos(0.2)]])
    _, res = kin.ik_camera(R_t @ pitch, p_t, kin.q_nominal)
    assert res > 0.1
    # and a target 2 m away is out of reach
    _, res = kin.ik_camera(R_t, p_t - [2.0, 0, 0], kin.q_nominal)
    assert res > 0.5
