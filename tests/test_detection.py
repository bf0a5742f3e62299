"""Mark detection on rendered images against the exact projections from the MuJoCo state."""

from __future__ import annotations

import cv2
import numpy as np
import pytest

from vsdemo.detect import detect_marks
from vsdemo.marks import mark_radii
from vsdemo.plant import Plant
from vsdemo.stereo import projection_matrix, triangulate


@pytest.fixture(scope="module", params=[False, True], ids=["no-aa", "aa"])
def plant(request):
    # One plant, one renderer, created and closed in this thread. The loop renders without
    # antialiasing (7 ms instead of 16 ms for both cameras); accuracy must hold either way.
    p = Plant("dual_arm", antialias=request.param)
    yield p
    p.close()


def _pose(plant, tilt_deg, offsets=None):
    kin = plant.kin
    R, p = kin.nominal_camera_target(None, tilt_deg, 1.0)
    q, res = kin.ik_camera(R, p, kin.q_nominal)
    assert res < 1e-8
    if offsets is not None:
        q[kin.cam_idx] += offsets
    return np.clip(q, kin.lower, kin.upper)


def test_detection_accuracy_at_random_poses(plant):
    rng = np.random.default_rng(7)
    errors = []
    for i in range(24):
        n = (3, 4, 5)[i % 3]
        q = _pose(plant, rng.uniform(-10, 10), rng.normal(scale=[0.01, 0.01, 0.005, 0.01]))
        plant.reset(q)
        plant.set_layout(n)
        images = dict(zip(("left", "right"), plant.render(), strict=True))
        truth = plant.true_marks_uv(n)
        for cam, img in images.items():
            assert img.shape == (240, 320, 3) and img.dtype == np.uint8
            uv, visible = detect_marks(img, n)
            assert visible.all(), (i, cam, visible)
            err = np.linalg.norm(uv - truth[cam], axis=1)
            # identity: each detection is nearest to its own mark's true projection
            d = np.linalg.norm(uv[:, None] - truth[cam][None], axis=2)
            np.testing.assert_array_equal(np.argmin(d, axis=1), np.arange(n))
            errors.append(err)
    e = np.concatenate(errors)
    assert e.mean() < 0.1
    assert e.max() < 0.3


def test_plate_is_bright_but_not_saturated(plant):
    plant.reset()
    plant.set_layout(4)
    left, _ = plant.render()
    gray = cv2.cvtColor(left, cv2.COLOR_RGB2GRAY)
    plate = gray[100:140, 100:120]  # between marks, left of centre
    assert 180 <= plate.mean() <= 220
    assert gray[:, :40].mean() < 0.5 * plate.mean()  # background clearly darker


def test_only_the_current_layout_is_rendered(plant):
    plant.reset()
    plant.set_layout(3)
    left, _ = plant.render()
    _, visible = detect_marks(left, 4)
    assert not visible.any()  # three discs are not a 4-mark plate
    _, visible = detect_marks(left, 3)
    assert visible.all()
    plant.set_layout(5)


def _yaw_putting_mark_on_border(plant, n, mark):
    """cam_r offset that puts ``mark``'s centre on the right image border (bisection)."""
    kin = plant.kin
    r = kin.joint_names.index("cam_r")
    q0 = kin.q_nominal

    def u_of(delta):
        q = q0.copy()
        q[r] += delta
        R, p = kin.camera_pose(q, "left")
        P = (kin.marks_world(q, n)[mark] - p) @ R
        return plant.K[0, 0] * P[0] / P[2] + plant.K[0, 2]

    lo, hi = 0.0, 0.3  # turning the camera left moves the image content right
    target = plant.width - 1.0
    assert u_of(lo) < target < u_of(hi)
    for _ in range(60):
        mid = 0.5 * (lo + hi)
        lo, hi = (mid, hi) if u_of(mid) < target else (lo, mid)
    q = q0.copy()
    q[r] += 0.5 * (lo + hi)
    return q


@pytest.mark.parametrize("n", [4, 5])
def test_mark_crossing_the_border_is_missing(plant, n):
    truth_uv = None
    # the square's marks 0 and 3 are on the image's right (plate x = world -y)
    q = _yaw_putting_mark_on_border(plant, n, 3)
    plant.reset(q)
    plant.set_layout(n)
    left, _ = plant.render()
    truth_uv = plant.true_marks_uv(n)["left"]
    assert truth_uv[3, 0] == pytest.approx(plant.width - 1.0, abs=1e-6)
    uv, visible = detect_marks(left, n)
    assert not visible[3] and np.isnan(uv[3]).all()
    # whatever is reported is in the right place (never a wrong identity)
    if visible.any():
        err = np.linalg.norm(uv[visible] - truth_uv[visible], axis=1)
        assert err.max() < 0.3
    # the fully visible marks are still named: their sizes fix the scale
    whole = np.ones(n, bool)
    whole[3] = False
    margin = plant.K[0, 0] * mark_radii(n) + 2
    whole &= truth_uv[:, 0] < plant.width - 1 - margin
    assert visible[whole].all()
    plant.reset()
    plant.set_layout(5)


def test_single_mark_needs_the_scale_hint(plant):
    plant.reset()
    plant.set_layout(4)
    left, _ = plant.render()
    truth = plant.true_marks_uv(4)["left"]
    P = plant.true_marks_camera(4)["left"]
    img = left.copy()
    plate_rgb = tuple(int(c) for c in left[110, 110])
    for i in (0, 1, 3):  # paint three marks out
        r = plant.K[0, 0] * mark_radii(4)[i] / P[i, 2] + 3
        cv2.circle(img, tuple(np.round(truth[i]).astype(int)), int(np.ceil(r)), plate_rgb, -1)
    uv, visible = detect_marks(img, 4)
    assert not visible.any()
    uv, visible = detect_marks(img, 4, scale_hint=plant.K[0, 0] / P[2, 2])
    np.testing.assert_array_equal(visible, [False, False, True, False])
    assert np.linalg.norm(uv[2] - truth[2]) < 0.3
    plant.set_layout(5)


def test_stereo_depth_from_detections(plant):
    plant.reset()
    kin = plant.kin
    q = plant.q
    for n in (3, 4, 5):
        plant.set_layout(n)
        left, right = plant.render()
        uv_l, vis_l = detect_marks(left, n)
        uv_r, vis_r = detect_marks(right, n)
        assert vis_l.all() and vis_r.all()
        R_l, p_l = kin.camera_pose(q, "left")
        R_r, p_r = kin.camera_pose(q, "right")
        if triangulate is not None:
            X = triangulate(
                uv_l,
                uv_r,
                projection_matrix(plant.K, R_l, p_l),
                projection_matrix(plant.K, R_r, p_r),
            )
        else:  # pragma: no cover
            P = [
                plant.K @ np.hstack([R.T, (-R.T @ p)[:, None]]) for R, p in ((R_l, p_l), (R_r, p_r))
            ]
            Xh = cv2.triangulatePoints(P[0], P[1], uv_l.T.copy(), uv_r.T.copy())
            X = (Xh[:3] / Xh[3]).T
        Z = ((X - p_l) @ R_l)[:, 2]
        Z_true = plant.true_marks_camera(n)["left"][:, 2]
        assert np.abs(Z - Z_true).mean() < 1e-3
        np.testing.assert_allclose(X, kin.marks_world(q, n), atol=3e-3)
    plant.set_layout(5)


def test_detection_on_synthetic_images(plant):
    plant.reset(_pose(plant, 6.0))
    for n in (3, 4, 5):
        plant.set_layout(n)
        truth = plant.true_marks_uv(n)
        for cam, img in zip(("left", "right"), plant.synth_images(), strict=True):
            uv, visible = detect_marks(img, n)
            assert visible.all()
            assert np.linalg.norm(uv - truth[cam], axis=1).max() < 0.3
    plant.reset()
    plant.set_layout(5)


def test_bad_images():
    blank = np.zeros((240, 320, 3), np.uint8)
    uv, visible = detect_marks(blank, 5)
    assert not visible.any() and np.isnan(uv).all() and uv.shape == (5, 2)
    white = np.full((240, 320, 3), 200, np.uint8)
    assert not detect_marks(white, 3)[1].any()
    with pytest.raises(ValueError):
        detect_marks(np.zeros((4, 4, 4, 4), np.uint8), 3)
    with pytest.raises(ValueError):
        detect_marks(blank, 6)


@pytest.mark.parametrize("n", [3, 4, 5])
def test_a_hidden_mark_is_missing_never_misplaced(plant, n):
    # Something white in front of one mark (a hand, a sticker): it simply is not there.
    plant.reset()
    plant.set_layout(n)
    left, _ = plant.render()
    truth = plant.true_marks_uv(n)["left"]
    r_px = plant.K[0, 0] * mark_radii(n) + 3  # f/Z·R with Z ≈ 1 m, plus the blurred rim
    mid = np.round(0.5 * (truth[0] + truth[1])).astype(int)  # plate between two marks
    level = int(np.median(left[mid[1] - 1 : mid[1] + 2, mid[0] - 1 : mid[0] + 2]))
    named = 0
    for k in range(n):
        img = left.copy()
        u, v = truth[k]
        cv2.circle(img, (round(u), round(v)), int(r_px[k]), (level,) * 3, thickness=-1)
        uv, visible = detect_marks(img, n)
        assert not visible[k]
        if visible.any():
            err = np.linalg.norm(uv[visible] - truth[visible], axis=1)
            assert err.max() < 0.3, (n, k, err)
        named += int(visible.sum())
    # Not vacuous: the others are mostly still found and named.
    assert named >= (n - 1) * n // 2
    plant.set_layout(5)
