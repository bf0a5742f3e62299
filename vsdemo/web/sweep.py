"""β_min against camera tilt for the Plots tab, computed off the UI thread.

β_min(J_d) comes from ``experiments.tilt_sweep``. β_min(L_d), the image Jacobian alone, is
added here from the same desired views: side by side they show DESIGN §4's point that L is
singular on the whole cylinder while J = L·ᶜJ_ARM is singular only where L's null twist is a
twist the arm can make.
"""

from __future__ import annotations

import threading
from dataclasses import replace
from typing import Any

import numpy as np
from numpy.typing import NDArray

from ..features import beta_min
from ..params import Params

_local = threading.local()


def _plant(scene_path: str) -> Any:
    """A plant of this thread's own (Pinocchio data must not be shared with the loop)."""
    from ..plant import Plant

    cache: dict[str, Any] = getattr(_local, "plants", {})
    _local.plants = cache
    if scene_path not in cache:
        cache[scene_path] = Plant(scene_path)
    return cache[scene_path]


def beta_sweep(
    loop: Any, marks: int, distance_m: float, tilts_deg: NDArray, features: str = "both"
) -> tuple[NDArray, NDArray]:
    """(β_min(J_d), β_min(L_d)) at each tilt; NaN where the goal is out of reach."""
    from ..experiments import tilt_sweep
    from ..loop import cams_for, desired_view, stacked_jacobian

    tilts = np.asarray(tilts_deg, dtype=float)
    beta_J = np.asarray(tilt_sweep(loop, marks, distance_m, tilts, features=features), float)
    plant = _plant(str(loop.scene_path))
    base = Params(marks=marks, distance_m=distance_m, features=features)
    cams = cams_for(features)
    beta_L = np.full(len(tilts), np.nan)
    for i, tilt in enumerate(tilts):
        view = desired_view(plant, plant.q_nominal, replace(base, tilt_deg=float(tilt)))
        if view.reachable:
            _, L = stacked_jacobian(plant, view.q_d, view.xi_d, view.Z_d, cams)
            beta_L[i] = beta_min(L)
    return beta_J, beta_L
