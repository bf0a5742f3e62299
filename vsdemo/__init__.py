"""vsdemo: image-based visual servoing with stereo depth, after the paper
"A Study on Visual Feedback Control of a Dual Arm Robot with Eight Joints".

The package follows the paper's pipeline: camera → features → Jacobian → control → plant →
loop → web. Importing ``vsdemo`` loads only the pure-numpy math core; the MuJoCo plant and
the viser app live in their own modules.
"""

from .camera import (
    intrinsics_from_fovy,
    look_at,
    project,
    rodrigues,
    twist_transform,
    world_to_camera,
)
from .control import LAWS, damped_pinv, get_law, saturate
from .features import (
    beta_min,
    condition_ratio,
    cylinder_tilt_deg,
    distance_to_cylinder,
    image_jacobian,
    min_triangle_area,
    sensitivity,
    singular_cylinder,
    singular_values,
    stack,
    tangent_error,
    theorem1_holds,
)
from .marks import mark_radii, plate_marks
from .stereo import projection_matrix, stereo_depths, triangulate

__all__ = [
    "LAWS",
    "beta_min",
    "condition_ratio",
    "cylinder_tilt_deg",
    "damped_pinv",
    "distance_to_cylinder",
    "get_law",
    "image_jacobian",
    "intrinsics_from_fovy",
    "look_at",
    "mark_radii",
    "min_triangle_area",
    "plate_marks",
    "project",
    "projection_matrix",
    "rodrigues",
    "saturate",
    "sensitivity",
    "singular_cylinder",
    "singular_values",
    "stack",
    "stereo_depths",
    "tangent_error",
    "theorem1_holds",
    "triangulate",
    "twist_transform",
    "world_to_camera",
]
__version__ = "0.1.0"
