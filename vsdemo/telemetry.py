"""The loop's telemetry: an immutable snapshot after every iteration.

Readers (web UI, CLI, experiments) only ever see these snapshots; they never touch the
simulation. Arrays inside are fresh copies owned by the snapshot.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
from numpy.typing import NDArray

from .params import Params

Array = NDArray[np.float64]

#: Status values, in the words the UI shows.
TRACKING = "tracking"
CONVERGED = "image converged"  #: the image is; the pose may not be (ER)
MARKS_LOST = "marks lost"
NEAR_SINGULAR = "near singular"
OUT_OF_REACH = "out of reach"
PAUSED = "paused"
ERROR = "error"


@dataclass(frozen=True)
class Pose:
    """A world pose: rotation (3, 3) and position (3,), OpenCV axes for cameras."""

    R: Array
    p: Array


@dataclass(frozen=True)
class Telemetry:
    """One iteration of the servo loop, as seen from outside."""

    t: float  #: simulated time, s
    iteration: int
    params: Params
    status: str  #: one of the status constants above
    message: str  #: human-readable detail (the exception text on ERROR)
    xi: dict[str, Array]  #: per camera ("left", "right"): measured marks (n, 2) px, NaN if missing
    xi_d: dict[str, Array]  #: per camera: desired marks (n, 2) px
    visible: dict[str, NDArray[np.bool_]]  #: per camera: which marks were found (n,)
    beta_min_J: float  #: β_min of the joint-space J (eq. 12), normalised image units
    beta_min_L: float  #: β_min of the stacked image Jacobian L (camera space)
    beta_min_J_d: float  #: β_min of J_d at the desired pose
    ER: float  #: sensitivity 1/β_min(J) (eq. 12)
    image_error_px: float  #: RMS of ξ − ξ_d over the features used
    position_error_mm: Array  #: camera position − reference, world frame (3,), mm
    q: Array  #: all joint positions (MuJoCo qpos order)
    qdot_cmd: Array  #: the camera-arm joint velocity command
    loop_hz: float  #: measured iterations per wall-clock second
    real_time_factor: float
    cameras: dict[str, Pose]  #: current camera poses
    camera_desired: dict[str, Pose]  #: desired (reference) camera poses
    marks_world: Array  #: current mark positions in the world (n, 3)
    plate: Pose
    cylinder_distance_mm: float  #: left camera centre to the 3-mark singular cylinder surface
    images: dict[str, NDArray[np.uint8]] = field(default_factory=dict)  #: H×W×3, with overlays

    @property
    def position_error_norm_mm(self) -> float:
        return float(np.linalg.norm(self.position_error_mm))
