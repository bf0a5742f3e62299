"""Control laws on a linear test system, and stereo triangulation against ground truth."""

import numpy as np
import pytest

from vsdemo import (
    LAWS,
    get_law,
    intrinsics_from_fovy,
    look_at,
    project,
    saturate,
    stereo_depths,
    world_to_camera,
)

K_CAM = intrinsics_from_fovy(26.0, 320, 240)


def simulate(law, J, theta0, K, dt=0.01, steps=3000):
    """ξ = J θ with the goal at θ = 0: integrate θ̇ = law(J, J, ξ, 0, K)."""
    theta = theta0.copy()
    for _ in range(steps):
        theta += dt * law(J, J, J @ theta, np.zeros(J.shape[0]), K)
    return theta


@pytest.mark.parametrize("name", list(LAWS))
def test_every_law_drives_a_linear_system_to_its_goal(name):
    rng = np.random.default_rng(6)
    J = rng.normal(size=(10, 4))
    theta0 = rng.normal(size=4)
    s = np.linalg.svd(J, compute_uv=False)
    K = 1.0 / s[0] ** 2 * 20 if name.startswith("transpose") else 2.0
    theta = simulate(get_law(name), J, theta0, K)
    assert np.linalg.norm(theta) < 1e-3 * np.linalg.norm(theta0)


def test_transpose_law_mode_decays_at_K_sigma_squared():
    # Each right singular direction decays as exp(-K σ² t): the slowest sets the settle time.
    rng = np.random.default_rng(7)
    J = rng.normal(size=(10, 4))
    _, s, Vt = np.linalg.svd(J)
    K, t = 0.5, 2.0
    theta0 = Vt[-1] * 1.0  # pure slowest mode
    theta = simulate(get_law("transpose-desired"), J, theta0, K, dt=1e-4, steps=int(t / 1e-4))
    assert theta @ Vt[-1] == pytest.approx(np.exp(-K * s[-1] ** 2 * t), rel=1e-3)


def test_damped_law_stays_finite_and_bounded_at_a_singular_J():
    J = np.zeros((6, 4))
    J[:, :2] = np.random.default_rng(8).normal(size=(6, 2))
    J[:, 2] = J[:, 0]  # rank 2: exactly singular
    e = np.ones(6)
    for name in LAWS:
        out = get_law(name)(J, J, e, np.zeros(6), 1.0)
        assert np.isfinite(out).all()
    dls = get_law("dls")(J, J, e, np.zeros(6), 1.0)
    # |σ/(σ²+λ²)| ≤ 1/(2λ) bounds the damped command.
    assert np.linalg.norm(dls) <= np.linalg.norm(e) / (2 * 0.05) + 1e-9
    zero = np.zeros((6, 4))
    assert np.array_equal(get_law("dls")(zero, zero, e, np.zeros(6), 1.0), np.zeros(4))


def test_laws_never_return_nan_on_bad_input():
    J = np.eye(4)
    xi = np.array([1.0, np.nan, 0.0, 0.0])
    for name in LAWS:
        assert np.array_equal(get_law(name)(J, J, xi, np.zeros(4), 1.0), np.zeros(4))
    with pytest.raises(ValueError, match="transpose-desired"):
        get_law("nonsense")


def test_saturation_keeps_direction():
    q = np.array([3.0, -1.0, 0.5])
    out = saturate(q, [1.0, 1.0, 1.0])
    assert np.max(np.abs(out)) == pytest.approx(1.0)
    np.testing.assert_allclose(out / np.linalg.norm(out), q / np.linalg.norm(q))
    np.testing.assert_array_equal(saturate([0.1, 0.2], 1.0), [0.1, 0.2])


def stereo_rig(baseline=0.12, distance=1.0):
    target = np.array([distance, 0.0, 0.0])
    poses = []
    for y in (baseline / 2, -baseline / 2):
        eye = np.array([0.0, y, 0.0])
        poses.append((look_at(eye, target), eye))
    return poses


def test_triangulation_recovers_points_exactly_without_noise():
    rng = np.random.default_rng(9)
    left, right = stereo_rig()
    P_w = rng.uniform([0.9, -0.1, -0.1], [1.1, 0.1, 0.1], size=(6, 3))
    uv_l = project(world_to_camera(P_w, *left), K_CAM)
    uv_r = project(world_to_camera(P_w, *right), K_CAM)
    P_est, Z_l, _ = stereo_depths(uv_l, uv_r, K_CAM, K_CAM, left, right)
    np.testing.assert_allclose(P_est, P_w, atol=1e-9)
    np.testing.assert_allclose(Z_l, world_to_camera(P_w, *left)[:, 2], atol=1e-9)


def test_triangulation_noise_matches_stereo_theory():
    # Depth noise ≈ Z² σ_disparity / (f b), with σ_disparity = √2 σ_px for parallel-ish views.
    rng = np.random.default_rng(10)
    left, right = stereo_rig()
    sigma = 0.2
    P_w = np.tile([[1.0, 0.0, 0.0]], (4000, 1))
    uv_l = project(world_to_camera(P_w, *left), K_CAM) + rng.normal(scale=sigma, size=(4000, 2))
    uv_r = project(world_to_camera(P_w, *right), K_CAM) + rng.normal(scale=sigma, size=(4000, 2))
    _, Z_l, _ = stereo_depths(uv_l, uv_r, K_CAM, K_CAM, left, right)
    Z_true = world_to_camera(P_w[:1], *left)[0, 2]
    expected = Z_true**2 * np.sqrt(2) * sigma / (K_CAM[0, 0] * 0.12)
    assert np.std(Z_l) == pytest.approx(expected, rel=0.25)
    assert abs(np.mean(Z_l) - Z_true) < 3 * expected / np.sqrt(4000) + 1e-4


def test_triangulation_marks_missing_points_nan():
    left, right = stereo_rig()
    uv = np.array([[100.0, 100.0], [np.nan, np.nan]])
    P_est, Z_l, _ = stereo_depths(uv, uv, K_CAM, K_CAM, left, right)
    assert np.isfinite(P_est[0]).all() and np.isnan(P_est[1]).all() and np.isnan(Z_l[1])


def test_gain_matrix_sets_mode_rates_k_sigma2_over_sigma2_plus_mu2():
    # θ̇ = −K J_dᵀ J θ with K = k (J_dᵀJ_d + μ²I)⁻¹: mode i decays at k σᵢ² / (σᵢ² + μ²).
    from vsdemo.control import gain_matrix

    rng = np.random.default_rng(11)
    U, _, Vt = np.linalg.svd(rng.normal(size=(10, 4)), full_matrices=False)
    s = np.array([3.0, 1.0, 0.05, 0.01])
    J = U @ np.diag(s) @ Vt
    k, mu, t, dt = 10.0, 0.05, 1.0, 1e-4
    Km = gain_matrix(J, k, mu)
    assert np.all(np.linalg.eigvalsh(0.5 * (Km + Km.T)) > 0)  # positive definite (eq. 16)
    law = get_law("transpose-desired")
    for i in range(4):
        theta = Vt[i].copy()
        for _ in range(int(t / dt)):
            theta += dt * law(J, J, J @ theta, np.zeros(10), Km)
        rate = k * s[i] ** 2 / (s[i] ** 2 + mu**2)
        # Forward Euler of ċ = −rate·c is exactly (1 − rate·dt)^N.
        assert theta @ Vt[i] == pytest.approx((1 - rate * dt) ** int(t / dt), rel=1e-6)


def test_each_law_uses_the_jacobian_its_name_says():
    rng = np.random.default_rng(12)
    J, J_d = rng.normal(size=(8, 4)), rng.normal(size=(8, 4))
    e = rng.normal(size=8)
    zero = np.zeros(8)
    expected = {
        "transpose-desired": -J_d.T @ e,
        "transpose-current": -J.T @ e,
        "pinv-current": -np.linalg.pinv(J) @ e,
        "pinv-desired": -np.linalg.pinv(J_d) @ e,
        "pinv-mean": -np.linalg.pinv(0.5 * (J + J_d)) @ e,
    }
    for name, want in expected.items():
        np.testing.assert_allclose(get_law(name)(J, J_d, e, zero, 1.0), want, rtol=1e-9)
