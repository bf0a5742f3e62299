"""Scenes: choosing the GL backend before MuJoCo loads, and loading MJCF files with errors
that name the file. Also the plate's geometry and the mark geoms every scene must have.

Without a display and without a user's choice, MUJOCO_GL defaults to ``egl`` (DESIGN §3).
Import this module before anything else imports mujoco.
"""

from __future__ import annotations

import os

_CHOSE_EGL = "MUJOCO_GL" not in os.environ and not os.environ.get("DISPLAY")
if _CHOSE_EGL:
    os.environ["MUJOCO_GL"] = "egl"
    os.environ.setdefault("PYOPENGL_PLATFORM", "egl")

from pathlib import Path  # noqa: E402

import mujoco  # noqa: E402
import numpy as np  # noqa: E402

from .kinematics import CAMERAS  # noqa: E402


def _use_egl_if_mujoco_came_first() -> None:
    """MuJoCo picks its GL backend when first imported. If something imported it before this
    module (with MUJOCO_GL unset and no display), it picked GLFW, which cannot work
    headless; switch the offscreen context class to EGL, as MUJOCO_GL=egl would have."""
    from mujoco.rendering.classic import gl_context

    cls = getattr(gl_context, "GLContext", None)
    if cls is not None and cls.__module__.startswith("mujoco.egl"):
        return
    try:
        from mujoco.egl import GLContext
    except Exception:  # leave MuJoCo's choice; render() will report its error
        return
    gl_context.GLContext = GLContext


if _CHOSE_EGL:
    _use_egl_if_mujoco_came_first()

SCENES_DIR = Path(__file__).resolve().parents[1] / "scenes"

#: Half the side of the square white plate, metres.
PLATE_HALF_SIZE = 0.13
#: The white surface lies this far behind the mark plane (plate frame z = 0 is the marks' faces).
PLATE_SURFACE_Z = -0.0002
#: The plate's four corners in the plate frame (x, y on the plate, z toward the camera).
PLATE_CORNERS = np.array(
    [
        [PLATE_HALF_SIZE, PLATE_HALF_SIZE, PLATE_SURFACE_Z],
        [-PLATE_HALF_SIZE, PLATE_HALF_SIZE, PLATE_SURFACE_Z],
        [-PLATE_HALF_SIZE, -PLATE_HALF_SIZE, PLATE_SURFACE_Z],
        [PLATE_HALF_SIZE, -PLATE_HALF_SIZE, PLATE_SURFACE_Z],
    ]
)

#: Geom groups of the mark layouts: triangle 3, square 4, centre mark and its post 5.
MARK_GROUPS = {3: (3,), 4: (4,), 5: (4, 5)}
#: The geoms of each layout, in plate_marks(n) order.
MARK_GEOMS = {
    3: tuple(f"mark3_{i}" for i in range(3)),
    4: tuple(f"mark4_{i}" for i in range(4)),
    5: (*(f"mark4_{i}" for i in range(4)), "mark5_4"),
}

_REQUIRED = {
    mujoco.mjtObj.mjOBJ_CAMERA: CAMERAS,
    mujoco.mjtObj.mjOBJ_SITE: ("left_cv", "right_cv", "plate"),
    mujoco.mjtObj.mjOBJ_GEOM: sorted({g for gs in MARK_GEOMS.values() for g in gs}),
}


class SceneError(Exception):
    """A scene file is missing, malformed or lacks what vsdemo needs."""


def resolve_scene(name_or_path: str | os.PathLike) -> Path:
    """``dual_arm`` / ``free_camera`` → ``scenes/<name>.xml``; anything else is a path."""
    s = str(name_or_path)
    if os.sep not in s and "/" not in s and not s.endswith(".xml"):
        return SCENES_DIR / f"{s}.xml"
    return Path(s)


def load_scene(name_or_path: str | os.PathLike) -> tuple[mujoco.MjModel, Path]:
    """Compile a scene; raise SceneError naming the file (with MuJoCo's message) on failure."""
    path = resolve_scene(name_or_path)
    if not path.is_file():
        raise SceneError(f"scene file not found: {path}")
    try:
        model = mujoco.MjModel.from_xml_path(str(path))
    except Exception as exc:  # MuJoCo raises ValueError with the parser's message
        raise SceneError(f"cannot load scene {path}: {exc}") from exc
    for objtype, names in _REQUIRED.items():
        for name in names:
            if mujoco.mj_name2id(model, objtype, name) < 0:
                kind = mujoco.mju_type2Str(objtype)
                raise SceneError(f"scene {path} has no {kind} named {name!r}")
    return model, path
