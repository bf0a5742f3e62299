"""Point features and their Jacobians: eqs. (5), (6), (11)–(15) and Fig. 2 of the paper.

ξ stacks the pixel coordinates (u₁, v₁, …, uₙ, vₙ) of n marks. The image Jacobian maps the
camera twist (v, ω), expressed in the camera's own OpenCV frame, to ξ̇. Pure numpy.
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np
from numpy.typing import ArrayLike, NDArray

Array = NDArray[np.float64]


def image_jacobian(uv: ArrayLike, Z: ArrayLike, K: ArrayLike) -> Array:
    """The stacked (2n, 6) image Jacobian of eq. (6), in pixels per (m or rad).

    With x = u − c_x, y = v − c_y and f = f_x = f_y the rows of point i are exactly eq. (6):

        [-f/Z   0    x/Z   x·y/f       -(x² + f²)/f   y ]
        [ 0    -f/Z  y/Z   (y² + f²)/f  -x·y/f        -x ]

    For f_x ≠ f_y the normalised interaction matrix L(x/f_x, y/f_y, Z) is computed first and
    its rows are scaled by f_x and f_y, since u = f_x·x_n + c_x and v = f_y·y_n + c_y.
    Skew is ignored (K[0, 1] must be 0).
    """
    uv = np.atleast_2d(np.asarray(uv, dtype=float))
    Z = np.asarray(Z, dtype=float).reshape(-1)
    K = np.asarray(K, dtype=float)
    if uv.shape[1] != 2 or uv.shape[0] != Z.shape[0]:
        raise ValueError(f"uv must be (n, 2) and Z (n,), got {uv.shape} and {Z.shape}")
    if abs(K[0, 1]) > 1e-12:
        raise ValueError("image_jacobian assumes zero skew")
    fx, fy, cx, cy = K[0, 0], K[1, 1], K[0, 2], K[1, 2]
    xn = (uv[:, 0] - cx) / fx
    yn = (uv[:, 1] - cy) / fy
    with np.errstate(divide="ignore"):
        iz = 1.0 / Z
    n = uv.shape[0]
    L = np.zeros((n, 2, 6))
    L[:, 0] = np.stack([-iz, 0 * iz, xn * iz, xn * yn, -(1 + xn**2), yn], axis=1)
    L[:, 1] = np.stack([0 * iz, -iz, yn * iz, 1 + yn**2, -xn * yn, -xn], axis=1)
    L[:, 0] *= fx
    L[:, 1] *= fy
    return L.reshape(2 * n, 6)


def stack(J_im: Sequence[ArrayLike], J_arm: Sequence[ArrayLike]) -> Array:
    """Eq. (5) for one or more cameras: J = [J_im(cam) · ᶜJ_ARM(cam)] stacked over cameras.

    Each J_im is (2n, 6) for one camera; each J_arm is that camera's (6, m) twist Jacobian in
    its own frame. Stacking rows of extra marks or cameras is eq. (13).
    """
    if len(J_im) != len(J_arm) or not J_im:
        raise ValueError("stack needs one arm Jacobian per image Jacobian")
    return np.vstack([np.asarray(a) @ np.asarray(b) for a, b in zip(J_im, J_arm, strict=True)])


def singular_values(J: ArrayLike) -> Array:
    """All singular values of J, largest first; NaN or inf entries give NaN."""
    J = np.asarray(J, dtype=float)
    if not np.isfinite(J).all():
        return np.full(min(J.shape), np.nan)
    return np.linalg.svd(J, compute_uv=False)


def beta_min(J: ArrayLike) -> float:
    """β_min(J), the smallest singular value (eq. 12); 0 when J is wide (rank < columns)."""
    J = np.asarray(J, dtype=float)
    if J.shape[0] < J.shape[1]:
        return 0.0
    return float(singular_values(J)[-1])


def sensitivity(J: ArrayLike) -> float:
    """ER = sup ‖Δθ‖/‖Δξ‖ = 1/β_min (eq. 12); inf when J is rank deficient."""
    J = np.asarray(J, dtype=float)
    if J.shape[0] < J.shape[1]:
        return float("inf")
    s = singular_values(J)
    b = float(s[-1])
    if not np.isfinite(b) or b <= 1e-12 * max(float(s[0]), 1e-300):
        return float("inf")
    return 1.0 / b


def condition_ratio(J: ArrayLike) -> float:
    """β_min / β_max, scale free: 0 for a singular J, 1 for an isotropic one."""
    s = singular_values(J)
    return float(s[-1] / s[0]) if s[0] > 0 else 0.0


def tangent_error(J_d: ArrayLike, xi: ArrayLike, xi_d: ArrayLike) -> Array:
    """The tangent-space error z = J_dᵀ (ξ − ξ_d) of eq. (15)."""
    e = np.asarray(xi, dtype=float).reshape(-1) - np.asarray(xi_d, dtype=float).reshape(-1)
    return np.asarray(J_d, dtype=float).T @ e


def min_triangle_area(uv: ArrayLike) -> float:
    """The smallest area (px²) of any triangle of image points: the determinants of eq. (11)."""
    uv = np.atleast_2d(np.asarray(uv, dtype=float))
    n = len(uv)
    areas = [
        0.5 * abs(np.linalg.det(np.column_stack([np.ones(3), uv[[i, j, k]]])))
        for i in range(n)
        for j in range(i + 1, n)
        for k in range(j + 1, n)
    ]
    return float(min(areas)) if areas else 0.0


def theorem1_holds(uv: ArrayLike, tol_px2: float = 1.0) -> bool:
    """Theorem 1's condition for 4 coplanar points: no three collinear in the image.

    When it holds, the (8, 6) image Jacobian has rank 6. ``tol_px2`` is the smallest triangle
    area that counts as not collinear.
    """
    uv = np.atleast_2d(np.asarray(uv, dtype=float))
    if len(uv) != 4:
        raise ValueError(f"Theorem 1 is about 4 points, got {len(uv)}")
    return min_triangle_area(uv) > tol_px2


def singular_cylinder(points: ArrayLike) -> tuple[Array, Array, float]:
    """The singular cylinder of Fig. 2 for three points: (centre, unit axis, radius).

    The cylinder contains the three points and its axis is the normal of their plane through
    their circumcentre; the radius is the circumradius. A camera whose centre lies on it sees
    a rank-deficient (6, 6) image Jacobian, whatever its orientation. On the axis itself the
    Jacobian is not singular.
    """
    P = np.asarray(points, dtype=float)
    if P.shape != (3, 3):
        raise ValueError(f"singular_cylinder needs 3 points (3, 3), got {P.shape}")
    a, b = P[1] - P[0], P[2] - P[0]
    normal = np.cross(a, b)
    nn = float(normal @ normal)
    if nn < 1e-18:
        raise ValueError("the three points are collinear: no circumcircle")
    # Circumcentre of a triangle in 3D.
    centre = P[0] + (np.cross(normal, a) * (b @ b) - np.cross(normal, b) * (a @ a)) / (2 * nn)
    axis = normal / np.sqrt(nn)
    radius = float(np.linalg.norm(P[0] - centre))
    return centre, axis, radius


def distance_to_cylinder(
    point: ArrayLike, centre: ArrayLike, axis: ArrayLike, radius: float
) -> float:
    """Signed distance of a point from the cylinder surface (negative inside)."""
    d = np.asarray(point, dtype=float) - np.asarray(centre, dtype=float)
    axis = np.asarray(axis, dtype=float)
    radial = d - (d @ axis) * axis
    return float(np.linalg.norm(radial) - radius)


def cylinder_tilt_deg(radius: float, distance: float) -> float:
    """The viewing angle off the normal at which a camera orbiting at ``distance`` from the
    circumcentre meets the cylinder: asin(r / D)."""
    return float(np.degrees(np.arcsin(radius / distance)))
