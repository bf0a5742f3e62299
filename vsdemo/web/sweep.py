"""β_min against camera tilt for the Plots tab, computed off the UI thread.

β_min(J_d) and β_min(L_d) at each goal, side by side: they show DESIGN §4's point that L is
singular on the whole cylinder while J = L·ᶜJ_ARM is singular only where L's null twist is a
twist the arm can make.
"""

from __future__ import annotations

from typing import Any

import numpy as np
from numpy.typing import NDArray


def beta_sweep(
    loop: Any, marks: int, distance_m: float, tilts_deg: NDArray, features: str = "both"
) -> tuple[NDArray, NDArray]:
    """(β_min(J_d), β_min(L_d)) at each tilt; NaN where the goal is out of reach."""
    from ..experiments import tilt_sweep

    tilts = np.asarray(tilts_deg, dtype=float)
    return tilt_sweep(loop, marks, distance_m, tilts, features=features, with_L=True)
