"""Pinhole camera geometry: intrinsics, projection (eq. 1), frames and twists.

Conventions (DESIGN §3): camera frames follow OpenCV, x right, y down, z forward.
Twists are ordered (v, ω) and expressed in the frame they belong to. Pixels are (u, v),
with the top image row at v = 0. Pure numpy.
"""

from __future__ import annotations

import numpy as np
from numpy.typing import ArrayLike, NDArray

Array = NDArray[np.float64]

#: MuJoCo cameras look along -Z with +Y up; OpenCV looks along +Z with +Y down.
D_CV = np.diag([1.0, -1.0, -1.0])


def intrinsics_from_fovy(fovy_deg: float, width: int, height: int) -> Array:
    """The 3×3 intrinsic matrix of a square-pixel camera with vertical field of view fovy.

    f = (H/2) / tan(fovy/2). The principal point is the centre of the pixel grid,
    ((W-1)/2, (H-1)/2), because pixel centres sit at integer coordinates.
    """
    if not 0.0 < fovy_deg < 180.0:
        raise ValueError(f"fovy must be in (0, 180) degrees, got {fovy_deg}")
    f = (height / 2.0) / np.tan(np.radians(fovy_deg) / 2.0)
    return np.array([[f, 0.0, (width - 1) / 2.0], [0.0, f, (height - 1) / 2.0], [0.0, 0.0, 1.0]])


def project(P_c: ArrayLike, K: ArrayLike) -> Array:
    """Perspective projection (eq. 1) of camera-frame points (n, 3) to pixels (n, 2)."""
    P_c = np.atleast_2d(np.asarray(P_c, dtype=float))
    K = np.asarray(K, dtype=float)
    Z = P_c[:, 2]
    with np.errstate(divide="ignore", invalid="ignore"):
        x_n = P_c[:, 0] / Z
        y_n = P_c[:, 1] / Z
    u = K[0, 0] * x_n + K[0, 1] * y_n + K[0, 2]
    v = K[1, 1] * y_n + K[1, 2]
    return np.stack([u, v], axis=1)


def world_to_camera(P_w: ArrayLike, R_wc: ArrayLike, p_wc: ArrayLike) -> Array:
    """Points (n, 3) in the world to a camera frame whose pose in the world is (R_wc, p_wc)."""
    P_w = np.atleast_2d(np.asarray(P_w, dtype=float))
    return (P_w - np.asarray(p_wc, dtype=float)) @ np.asarray(R_wc, dtype=float)


def R_world_cv_from_mujoco(cam_xmat: ArrayLike) -> Array:
    """The OpenCV camera rotation in the world from MuJoCo's ``cam_xmat`` (flat 9 or 3×3)."""
    return np.asarray(cam_xmat, dtype=float).reshape(3, 3) @ D_CV


def skew(w: ArrayLike) -> Array:
    """The cross-product matrix [w]× such that [w]× a = w × a."""
    x, y, z = np.asarray(w, dtype=float)
    return np.array([[0.0, -z, y], [z, 0.0, -x], [-y, x, 0.0]])


def rodrigues(w: ArrayLike) -> Array:
    """The rotation exp([w]×) of the rotation vector w (axis times angle, radians)."""
    w = np.asarray(w, dtype=float)
    theta = float(np.linalg.norm(w))
    W = skew(w)
    if theta < 1e-12:
        return np.eye(3) + W
    return np.eye(3) + np.sin(theta) / theta * W + (1 - np.cos(theta)) / theta**2 * (W @ W)


def look_at(eye: ArrayLike, target: ArrayLike, up: ArrayLike = (0.0, 0.0, 1.0)) -> Array:
    """The OpenCV camera rotation in the world for a camera at ``eye`` looking at ``target``.

    Columns are the camera's x (right), y (down) and z (forward) axes in world coordinates.
    """
    z = np.asarray(target, dtype=float) - np.asarray(eye, dtype=float)
    z /= np.linalg.norm(z)
    x = np.cross(z, np.asarray(up, dtype=float))
    if np.linalg.norm(x) < 1e-9:
        raise ValueError("look_at: the viewing direction is parallel to 'up'")
    x /= np.linalg.norm(x)
    y = np.cross(z, x)
    return np.stack([x, y, z], axis=1)


def twist_transform(R_ab: ArrayLike, p_ab: ArrayLike) -> Array:
    """The 6×6 map from a body twist of frame a to the body twist of a rigidly attached frame b.

    (R_ab, p_ab) is frame b's pose in frame a. This is what stacks both cameras of a stereo
    rig into one Jacobian: ᶜJ_ARM of camera b is ``twist_transform(R_ab, p_ab) @ J_a``, with
    ω_b = R_abᵀ ω_a and v_b = R_abᵀ (v_a + ω_a × p_ab).
    """
    R_ab = np.asarray(R_ab, dtype=float)
    p_ab = np.asarray(p_ab, dtype=float)
    R_ba = R_ab.T
    X = np.zeros((6, 6))
    X[:3, :3] = R_ba
    X[:3, 3:] = -R_ba @ skew(p_ab)
    X[3:, 3:] = R_ba
    return X


def in_view(
    uv: ArrayLike, width: int, height: int, margin: float | ArrayLike = 0.0
) -> NDArray[np.bool_]:
    """Which pixels (n, 2) lie inside the image, at least ``margin`` (scalar or (n,)) pixels from
    the border."""
    margin = np.asarray(margin, dtype=float)
    uv = np.atleast_2d(np.asarray(uv, dtype=float))
    ok = np.isfinite(uv).all(axis=1)
    u, v = uv[:, 0], uv[:, 1]
    with np.errstate(invalid="ignore"):
        ok &= (u >= margin) & (u <= width - 1 - margin) & (v >= margin) & (v <= height - 1 - margin)
    return ok
