"""The Jacobian at a pose, and the goal: eqs. (5)–(6) on the robot, and ξ_d, J_d = J(θ_d).

Image quantities are in normalised image units (pixels / f), so K and β_min do not depend
on the image size.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from .camera import project, twist_transform, world_to_camera
from .features import beta_min, image_jacobian, stack
from .kinematics import CAMERAS
from .params import Params
from .plant import Plant
from .telemetry import Pose

Array = NDArray[np.float64]
#: IK residuals above this (m and rad) mean the goal is out of the arm's reach.
REACH_TOLERANCE = 1e-6


def cams_for(features: str) -> tuple[str, ...]:
    """The cameras whose marks enter ξ: "left", "right" or "both"."""
    return CAMERAS if features == "both" else (features,)


def stacked_jacobian(
    plant: Plant, q: Array, xi: dict[str, Array], Z: dict[str, Array], cams: tuple[str, ...]
) -> tuple[Array, Array]:
    """(J, L) over the chosen cameras, normalised units.

    J stacks J_im(cam)·ᶜJ_ARM(cam) (eq. 5): each camera's rows through its own arm Jacobian.
    L stacks the image Jacobians (eq. 6) as twists of ONE frame, the first camera's: the
    other camera's rows go through ``twist_transform`` so both cameras see the same twist.
    """
    kin, f = plant.kin, plant.K[0, 0]
    L = [image_jacobian(xi[cam], Z[cam], plant.K) / f for cam in cams]
    J = stack(L, [kin.camera_jacobian(q, cam) for cam in cams])
    # The image rows as twists of the first camera: the rig is rigid (eq. 13 across cameras).
    to_first = [np.eye(6)] + [twist_transform(*kin.stereo_extrinsics())] * (len(cams) - 1)
    return J, stack(L, to_first)


@dataclass(frozen=True)
class DesiredView:
    """The goal: where the camera should be relative to the plate, and what it then sees."""

    theta_d: Array  #: camera-arm joints at the desired pose
    q_d: Array  #: full configuration at the desired pose
    T_pc: dict[str, Pose]  #: desired camera poses in the plate frame (they move with it)
    xi_d: dict[str, Array]  #: desired pixels per camera (n, 2)
    Z_d: dict[str, Array]  #: desired depths per camera (n,)
    J_d: Array  #: stacked J at the desired pose (eq. 5 at θ_d)
    beta_min_J_d: float
    beta_min_L_d: float
    reachable: bool  #: the arm can put the camera there


def desired_view(plant: Plant, q: Array, params: Params) -> DesiredView:
    """Solve the desired camera pose for the tilt and distance, the plate where it is in q."""
    kin = plant.kin
    R_t, p_t = kin.nominal_camera_target(q, params.tilt_deg, params.distance_m)
    q_d, residual = kin.ik_camera(R_t, p_t, q)
    R_wp, p_wp = kin.plate_pose(q_d)
    marks_w = kin.marks_world(q_d, params.marks)
    T_pc, xi_d, Z_d = {}, {}, {}
    for cam in CAMERAS:
        R_wc, p_wc = kin.camera_pose(q_d, cam)
        T_pc[cam] = Pose(R_wp.T @ R_wc, R_wp.T @ (p_wc - p_wp))
        P_c = world_to_camera(marks_w, R_wc, p_wc)
        xi_d[cam], Z_d[cam] = project(P_c, plant.K), P_c[:, 2]
    J_d, L_d = stacked_jacobian(plant, q_d, xi_d, Z_d, cams_for(params.features))
    return DesiredView(
        theta_d=q_d[plant.cam_idx].copy(),
        q_d=q_d,
        T_pc=T_pc,
        xi_d=xi_d,
        Z_d=Z_d,
        J_d=J_d,
        beta_min_J_d=beta_min(J_d),
        beta_min_L_d=beta_min(L_d),
        reachable=bool(residual < REACH_TOLERANCE),
    )
