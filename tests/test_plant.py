"""The MuJoCo plant: scene errors, servo tracking, scripted plate motion, analytic cameras."""

from __future__ import annotations

import numpy as np
import pytest

from vsdemo.camera import in_view
from vsdemo.marks import mark_radii
from vsdemo.plant import Plant, SceneError, load_scene, min_jerk, resolve_scene
from vsdemo.scene import MARK_GEOMS, PLATE_CORNERS


@pytest.fixture(scope="module", params=["dual_arm", "free_camera"])
def plant(request):
    p = Plant(request.param)
    yield p
    p.close()


def test_missing_scene_names_the_file(tmp_path):
    missing = tmp_path / "nope.xml"
    with pytest.raises(SceneError, match=r"nope\.xml"):
        load_scene(missing)
    with pytest.raises(SceneError, match=r"no_such_scene\.xml"):
        Plant("no_such_scene")


def test_malformed_scene_names_the_file_and_mujoco_message(tmp_path):
    bad = tmp_path / "broken.xml"
    bad.write_text("<mujoco><worldbody><body name='robot'></worldbody></mujoco>")
    with pytest.raises(SceneError, match=r"broken\.xml") as info:
        load_scene(bad)
    assert "XML" in str(info.value) or "Error" in str(info.value)
    # a well-formed scene without the cameras and marks is refused, naming what is missing
    empty = tmp_path / "empty.xml"
    empty.write_text(
        "<mujoco><worldbody><body name='robot'><geom size='0.1'/></body></worldbody></mujoco>"
    )
    with pytest.raises(SceneError, match=r"empty\.xml.*left"):
        Plant(empty)


def test_scene_names_resolve_to_repo_scenes():
    for name in ("dual_arm", "free_camera"):
        path = resolve_scene(name)
        assert path.name == f"{name}.xml" and path.parent.name == "scenes" and path.is_file()


def test_intrinsics_and_limits(plant):
    f = 120.0 / np.tan(np.radians(13.0))
    np.testing.assert_allclose(plant.K, [[f, 0, 159.5], [0, f, 119.5], [0, 0, 1]])
    assert len(plant.velocity_limits) == len(plant.cam_idx)
    assert np.all(plant.velocity_limits > 0)
    np.testing.assert_allclose(plant.q, plant.q_nominal)
    np.testing.assert_allclose(plant.ref, plant.q_nominal)


def test_servos_track_integrated_velocity(plant):
    plant.reset()
    n = len(plant.cam_idx)
    qdot = np.resize([0.04, -0.03, 0.02, 0.05], n)
    q0 = plant.q_cam
    t0 = plant.time
    for _ in range(25):
        plant.step(qdot, 0.02)
    assert plant.time - t0 == pytest.approx(0.5, abs=1e-9)
    # the reference is the integral of the command ...
    np.testing.assert_allclose(plant.ref[plant.cam_idx], q0 + 0.5 * qdot, atol=1e-12)
    # ... and the servos follow it closely (1e-5 m or rad, well under 0.1 mm / 0.1 mrad)
    np.testing.assert_allclose(plant.q_cam, plant.ref[plant.cam_idx], atol=1e-5)
    # the object arm holds still meanwhile
    np.testing.assert_allclose(plant.q[plant.obj_idx], plant.q_nominal[plant.obj_idx], atol=1e-6)


def test_velocity_command_is_clamped_and_refs_stay_in_limits(plant):
    plant.reset()
    n = len(plant.cam_idx)
    q0 = plant.q_cam
    plant.step(np.full(n, 100.0), 0.1)
    np.testing.assert_allclose(plant.ref[plant.cam_idx] - q0, 0.1 * plant.velocity_limits)
    z = plant.joint_names.index("cam_z")
    for _ in range(40):
        plant.step(np.where(plant.cam_idx == z, 100.0, 0.0), 0.2)
    assert plant.ref[z] == pytest.approx(plant.upper[z])
    with pytest.raises(ValueError):
        plant.step(np.zeros(n + 1), 0.02)
    with pytest.raises(ValueError):
        plant.step(np.full(n, np.nan), 0.02)
    plant.reset()


def test_vertical_step_raises_plate_120mm(plant):
    plant.reset()
    n = len(plant.cam_idx)
    R0, c0 = plant.plate_pose()
    plant.start_motion("vertical-step")
    assert not plant.motion_done
    for _ in range(10):
        plant.step(np.zeros(n), 0.02)
    mid = plant.plate_pose()[1][2] - c0[2]
    assert 0.0 < mid < 0.12
    for _ in range(40):
        plant.step(np.zeros(n), 0.02)
    assert plant.motion_done
    R1, c1 = plant.plate_pose()
    dz = c1 - c0
    assert dz[2] == pytest.approx(0.120, abs=1e-3)
    # ... and, as in the paper, the plate turned slightly: -1.8° about the vertical.
    normal_turn = np.degrees(np.arccos(np.clip(R0[:, 2] @ R1[:, 2], -1, 1)))
    assert normal_turn == pytest.approx(1.8, abs=0.01) and abs(R1[2, 2] - R0[2, 2]) < 1e-9
    # kinematics agrees with MuJoCo about the moved plate
    np.testing.assert_allclose(plant.kin.plate_pose(plant.q)[1], plant.plate_pose()[1], atol=1e-12)
    with pytest.raises(ValueError, match="range"):
        plant.start_motion("vertical-step")  # a second step would leave the 150 mm stroke
    plant.start_motion("vertical-step", reverse=True)  # stepping back is fine
    plant.reset()


def test_rotation_step_turns_plate_10_degrees(plant):
    plant.reset()
    n = len(plant.cam_idx)
    R0 = plant.plate_pose()[0]
    plant.start_motion("rotation-step", t0=plant.time + 0.1)
    for _ in range(40):
        plant.step(np.zeros(n), 0.02)
    R1 = plant.plate_pose()[0]
    ang = np.degrees(np.arccos((np.trace(R0.T @ R1) - 1) / 2))
    assert ang == pytest.approx(10.0, abs=0.01)
    axis = R0 @ np.array([R0.T @ R1 - R1.T @ R0][0][[2, 0, 1], [1, 2, 0]])
    np.testing.assert_allclose(axis / np.linalg.norm(axis), [0, 0, 1], atol=1e-6)
    with pytest.raises(ValueError):
        plant.start_motion("somersault")
    plant.start_motion(None)
    assert plant.motion_done
    plant.reset()


def test_min_jerk_profile():
    assert min_jerk(0.0) == (0.0, 0.0) and min_jerk(1.0) == (1.0, 0.0)
    assert min_jerk(0.5)[0] == pytest.approx(0.5)
    assert min_jerk(0.5)[1] == pytest.approx(1.875)


def test_marks_in_view_of_both_cameras_at_nominal(plant):
    plant.reset()
    for n in (3, 4, 5):
        uv = plant.true_marks_uv(n)
        P = plant.true_marks_camera(n)
        for cam in ("left", "right"):
            assert np.all(P[cam][:, 2] > 0.9)
            margin = plant.K[0, 0] * mark_radii(n) / P[cam][:, 2] + 5
            assert in_view(uv[cam], plant.width, plant.height, margin.max()).all()
        # the left camera looks along the plate normal at the plate centre
        assert P["left"][:, 2][: min(n, 4)] == pytest.approx(1.0, abs=1e-6)


def test_true_marks_agree_with_kinematics(plant):
    plant.reset()
    q = plant.q
    for n in (3, 4, 5):
        np.testing.assert_allclose(
            plant.true_marks_world(n), plant.kin.marks_world(q, n), atol=1e-12
        )
    assert len(MARK_GEOMS[5]) == 5 and PLATE_CORNERS.shape == (4, 3)


def test_set_layout_selects_geom_groups(plant):
    plant.set_layout(3)
    assert list(plant.scene_option.geomgroup) == [1, 1, 1, 1, 0, 0]
    plant.set_layout(4)
    assert list(plant.scene_option.geomgroup) == [1, 1, 1, 0, 1, 0]
    plant.set_layout(5)
    assert list(plant.scene_option.geomgroup) == [1, 1, 1, 0, 1, 1]
    with pytest.raises(ValueError):
        plant.set_layout(6)


def test_synth_images_draw_marks_at_true_positions(plant):
    plant.reset()
    for n in (3, 4, 5):
        plant.set_layout(n)
        left, right = plant.synth_images()
        uv = plant.true_marks_uv(n)
        for img, cam in ((left, "left"), (right, "right")):
            assert img.shape == (plant.height, plant.width, 3) and img.dtype == np.uint8
            for u, v in np.round(uv[cam]).astype(int):
                assert img[v, u].max() < 40  # black mark
            assert img[2, 2].max() < 120  # grey background
        # plate white between marks
        assert left[int(uv["left"][0, 1]), round(159.5 + 0.11 * plant.K[0, 0])].min() > 180
        hidden = {"left": np.zeros(n, bool), "right": np.ones(n, bool)}
        left, _ = plant.synth_images(uv["left"], uv["right"], visible=hidden)
        u, v = np.round(uv["left"][0]).astype(int)
        assert left[v, u].min() > 180
    plant.set_layout(5)
