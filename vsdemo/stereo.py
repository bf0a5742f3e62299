"""Stereo depth: triangulating marks from the two cameras.

The paper's point: with both images the depth Z_i of every mark is measured at every pose,
so the image Jacobian (eq. 6) is exact everywhere, not only near the desired pose.
"""

from __future__ import annotations

import cv2
import numpy as np
from numpy.typing import ArrayLike, NDArray

from .camera import world_to_camera

Array = NDArray[np.float64]


def projection_matrix(K: ArrayLike, R_wc: ArrayLike, p_wc: ArrayLike) -> Array:
    """The 3×4 matrix P = K [R_cw | t_cw] of a camera whose world pose is (R_wc, p_wc)."""
    R_cw = np.asarray(R_wc, dtype=float).T
    t_cw = -R_cw @ np.asarray(p_wc, dtype=float)
    return np.asarray(K, dtype=float) @ np.hstack([R_cw, t_cw[:, None]])


def triangulate(
    uv_left: ArrayLike, uv_right: ArrayLike, P_left: ArrayLike, P_right: ArrayLike
) -> Array:
    """World points (n, 3) from matched pixels in two views (linear DLT, OpenCV).

    Rows where either pixel is not finite come back as NaN.
    """
    uv_left = np.atleast_2d(np.asarray(uv_left, dtype=float))
    uv_right = np.atleast_2d(np.asarray(uv_right, dtype=float))
    out = np.full((len(uv_left), 3), np.nan)
    ok = np.isfinite(uv_left).all(axis=1) & np.isfinite(uv_right).all(axis=1)
    if ok.any():
        X = cv2.triangulatePoints(
            np.asarray(P_left, dtype=float),
            np.asarray(P_right, dtype=float),
            uv_left[ok].T.copy(),
            uv_right[ok].T.copy(),
        )
        out[ok] = (X[:3] / X[3]).T
    return out


def stereo_depths(
    uv_left: ArrayLike,
    uv_right: ArrayLike,
    K_left: ArrayLike,
    K_right: ArrayLike,
    pose_left: tuple[ArrayLike, ArrayLike],
    pose_right: tuple[ArrayLike, ArrayLike],
) -> tuple[Array, Array, Array]:
    """Triangulate marks and return (world points, depths in the left camera, in the right).

    ``pose_*`` are the cameras' world poses (R_wc, p_wc) in OpenCV axes. The depths are the
    Z_i that eq. (6) needs for each camera's rows.
    """
    P_w = triangulate(
        uv_left,
        uv_right,
        projection_matrix(K_left, *pose_left),
        projection_matrix(K_right, *pose_right),
    )
    Z_left = world_to_camera(P_w, *pose_left)[:, 2]
    Z_right = world_to_camera(P_w, *pose_right)[:, 2]
    return P_w, Z_left, Z_right
