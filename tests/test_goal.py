"""J at a pose (eq. 5) across both cameras: the rig's twist transform against Pinocchio."""

import numpy as np
import pytest

from vsdemo.goal import desired_view, stacked_jacobian
from vsdemo.params import Params
from vsdemo.plant import Plant


@pytest.mark.parametrize("scene", ["dual_arm", "free_camera"])
def test_stacked_L_in_the_left_frame_reproduces_J(scene):
    # ᶜJ_ARM(right) = twist_transform(left→right) · ᶜJ_ARM(left) for a rigid rig, so the
    # image rows stacked in the left camera's twist frame, times ᶜJ_ARM(left), must be J.
    plant = Plant(scene)
    rng = np.random.default_rng(13)
    view = desired_view(plant, plant.q_nominal, Params(tilt_deg=6.0))
    for _ in range(5):
        q = view.q_d.copy()
        q[plant.cam_idx] += rng.normal(scale=0.02, size=len(plant.cam_idx))
        J, L = stacked_jacobian(plant, q, view.xi_d, view.Z_d, ("left", "right"))
        np.testing.assert_allclose(L @ plant.kin.camera_jacobian(q, "left"), J, atol=1e-12)


def test_goal_sees_the_marks_where_the_plate_puts_them():
    plant = Plant("dual_arm")
    view = desired_view(plant, plant.q_nominal, Params(marks=5, tilt_deg=8.0))
    plant.reset(view.q_d)
    truth = plant.true_marks_uv(5)
    for cam in ("left", "right"):
        np.testing.assert_allclose(view.xi_d[cam], truth[cam], atol=1e-9)
    assert view.reachable and view.beta_min_J_d > 0
