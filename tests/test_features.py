"""The math core against theory: eq. (6) by finite differences, Fig. 2, Theorem 1, eq. (14)."""

import numpy as np
import pytest

from vsdemo import (
    beta_min,
    condition_ratio,
    cylinder_tilt_deg,
    image_jacobian,
    intrinsics_from_fovy,
    look_at,
    plate_marks,
    project,
    rodrigues,
    sensitivity,
    singular_cylinder,
    tangent_error,
    theorem1_holds,
    twist_transform,
    world_to_camera,
)

K_CAM = intrinsics_from_fovy(26.0, 320, 240)


def moved_projection(P_c, K, twist, h):
    """Pixels of camera-frame points after the camera moves by the body twist × h."""
    v, w = twist[:3], twist[3:]
    R = rodrigues(w * h)
    return project((P_c - v * h) @ R, K)


def fd_jacobian(P_c, K, twist, h=1e-6):
    return (
        (moved_projection(P_c, K, twist, h) - moved_projection(P_c, K, twist, -h)) / (2 * h)
    ).reshape(-1)


def camera_at(centre, target=(0, 0, 0), up=(0, 1, 0)):
    return look_at(centre, target, up), np.asarray(centre, float)


def L_of(points_w, pose, K=K_CAM):
    P_c = world_to_camera(points_w, *pose)
    return image_jacobian(project(P_c, K), P_c[:, 2], K)


@pytest.mark.parametrize("fy_scale", [1.0, 1.3])
def test_image_jacobian_matches_finite_differences(fy_scale):
    rng = np.random.default_rng(0)
    K = K_CAM.copy()
    K[1, 1] *= fy_scale
    for _ in range(20):
        P_c = rng.uniform([-0.3, -0.3, 0.6], [0.3, 0.3, 1.6], size=(5, 3))
        twist = rng.normal(size=6)
        J = image_jacobian(project(P_c, K), P_c[:, 2], K)
        fd = fd_jacobian(P_c, K, twist)
        assert np.linalg.norm(J @ twist - fd) / np.linalg.norm(fd) < 1e-6


def test_image_jacobian_is_eq6_in_pixels():
    f = K_CAM[0, 0]
    cx, cy = K_CAM[0, 2], K_CAM[1, 2]
    u, v, Z = 200.0, 50.0, 0.9
    x, y = u - cx, v - cy
    eq6 = np.array(
        [
            [-f / Z, 0, x / Z, x * y / f, -(x**2 + f**2) / f, y],
            [0, -f / Z, y / Z, (y**2 + f**2) / f, -x * y / f, -x],
        ]
    )
    np.testing.assert_allclose(image_jacobian([[u, v]], [Z], K_CAM), eq6, rtol=1e-12)


def test_twist_transform_stacks_a_rigidly_attached_camera():
    rng = np.random.default_rng(1)
    R_ab = rodrigues([0.0, 0.05, 0.0])
    p_ab = np.array([-0.12, 0.0, 0.0])
    P_a = rng.uniform([-0.2, -0.2, 0.8], [0.2, 0.2, 1.2], size=(4, 3))
    P_b = (P_a - p_ab) @ R_ab
    twist_a = rng.normal(size=6)

    def pixels_b(h):
        # The rig (frame a) moves by exp(h·twist_a); camera b rides along.
        v, w = twist_a[:3], twist_a[3:]
        R = rodrigues(w * h)
        P_a_new = (P_a - v * h) @ R
        return project((P_a_new - p_ab) @ R_ab, K_CAM)

    fd = ((pixels_b(1e-6) - pixels_b(-1e-6)) / 2e-6).reshape(-1)
    J = image_jacobian(project(P_b, K_CAM), P_b[:, 2], K_CAM) @ twist_transform(R_ab, p_ab)
    assert np.linalg.norm(J @ twist_a - fd) / np.linalg.norm(fd) < 1e-6


def test_plate_layouts_match_fig3():
    tri = plate_marks(3)
    edges = [np.linalg.norm(tri[i] - tri[(i + 1) % 3]) for i in range(3)]
    np.testing.assert_allclose(edges, 0.120, atol=1e-12)
    sq = plate_marks(4)
    np.testing.assert_allclose(sorted(np.linalg.norm(sq - sq[0], axis=1))[1:3], 0.120)
    five = plate_marks(5)
    np.testing.assert_allclose(five[4], [0, 0, 0.060])
    for bad in (0, 2, 6, 3.5):
        with pytest.raises(ValueError, match="3, 4 or 5"):
            plate_marks(bad)


def test_singular_cylinder_geometry():
    centre, axis, radius = singular_cylinder(plate_marks(3))
    np.testing.assert_allclose(centre, 0, atol=1e-12)
    np.testing.assert_allclose(np.abs(axis), [0, 0, 1], atol=1e-12)
    assert radius == pytest.approx(0.120 / np.sqrt(3))  # 69.28 mm
    assert cylinder_tilt_deg(radius, 1.0) == pytest.approx(3.972, abs=1e-3)


def test_camera_on_the_singular_cylinder_makes_L_singular():
    rng = np.random.default_rng(2)
    marks = plate_marks(3)
    centre, axis, r = singular_cylinder(marks)
    for _ in range(12):
        phi = rng.uniform(0, 2 * np.pi)
        height = rng.uniform(0.6, 1.4)
        eye = centre + r * np.array([np.cos(phi), np.sin(phi), 0]) + height * axis
        # Several orientations of the same centre: rank does not depend on attitude.
        target = rng.uniform(-0.05, 0.05, size=3)
        R, p = camera_at(eye, target)
        R = R @ rodrigues(rng.normal(scale=0.05, size=3))
        assert (world_to_camera(marks, R, p)[:, 2] > 0).all()
        assert condition_ratio(L_of(marks, (R, p))) < 1e-6
        assert sensitivity(L_of(marks, (R, p))) > 1e3 * sensitivity(
            L_of(marks, camera_at(centre + axis))
        )


def test_camera_on_the_cylinder_axis_is_not_singular():
    marks = plate_marks(3)
    centre, axis, r = singular_cylinder(marks)
    on_axis = condition_ratio(L_of(marks, camera_at(centre + axis)))
    assert on_axis > 1e-3
    # Inside and outside the cylinder L is regular; it dips only on it.
    for offset in (0.3 * r, 2.0 * r):
        eye = centre + axis + offset * np.array([1.0, 0, 0])
        assert condition_ratio(L_of(marks, camera_at(eye))) > 1e-4


def random_plane_points(rng, n):
    normal = rng.normal(size=3)
    normal /= np.linalg.norm(normal)
    e1 = np.cross(normal, [1.0, 0, 0])
    e1 /= np.linalg.norm(e1)
    e2 = np.cross(normal, e1)
    ab = rng.uniform(-0.1, 0.1, size=(n, 2))
    return ab[:, :1] * e1 + ab[:, 1:] * e2 + np.array([0, 0, 1.0])


def test_theorem1_four_coplanar_points_give_rank_6():
    rng = np.random.default_rng(3)
    checked = 0
    for _ in range(200):
        P_c = random_plane_points(rng, 4)
        uv = project(P_c, K_CAM)
        if not theorem1_holds(uv, tol_px2=20.0):
            continue
        L = image_jacobian(uv, P_c[:, 2], K_CAM)
        assert np.linalg.matrix_rank(L, tol=1e-8 * np.linalg.norm(L)) == 6
        checked += 1
    assert checked > 150


def test_theorem1_detects_collinear_images():
    uv = np.array([[0.0, 0.0], [10.0, 10.0], [20.0, 20.0], [0.0, 30.0]])
    assert not theorem1_holds(uv)
    with pytest.raises(ValueError):
        theorem1_holds(uv[:3])


def test_eq14_adding_a_point_never_lowers_beta_min():
    rng = np.random.default_rng(4)
    for _ in range(300):
        P_c = rng.uniform([-0.3, -0.3, 0.6], [0.3, 0.3, 1.5], size=(rng.integers(3, 7), 3))
        extra = rng.uniform([-0.3, -0.3, 0.6], [0.3, 0.3, 1.5], size=(1, 3))
        J_n = image_jacobian(project(P_c, K_CAM), P_c[:, 2], K_CAM)
        P_n1 = np.vstack([P_c, extra])
        J_n1 = image_jacobian(project(P_n1, K_CAM), P_n1[:, 2], K_CAM)
        assert beta_min(J_n1) >= beta_min(J_n) - 1e-9 * beta_min(J_n1)


def test_paper_geometry_orders_beta_min():
    # About 1000 mm from the plate, the optical axis 10° off the plate normal (eq. 17).
    a = np.radians(10.0)
    pose = camera_at(np.array([np.sin(a), 0.0, np.cos(a)]) * 1.0)
    b = [beta_min(L_of(plate_marks(n), pose)) for n in (3, 4, 5)]
    assert b[0] < b[1] < b[2]
    # The raised fifth mark decouples translation from rotation: a large gain.
    assert b[2] > 2.0 * b[1]


def test_tangent_error_eq15():
    rng = np.random.default_rng(5)
    J_d = rng.normal(size=(8, 6))
    xi, xi_d = rng.normal(size=8), rng.normal(size=8)
    np.testing.assert_allclose(tangent_error(J_d, xi, xi_d), J_d.T @ (xi - xi_d))
