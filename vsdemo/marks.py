"""The paper's plates (Fig. 3): mark layouts and radii, in the plate frame.

The plate frame has its origin at the plate centre, +z toward the camera. The 3-mark
triangle, the 4-mark square and the 5-mark square-plus-post all share that centre, which
is also the triangle's circumcentre, so the singular cylinder's axis is the plate normal
through the origin.

Each mark has its own radius so that detection can tell which mark is which (DESIGN §3).
"""

from __future__ import annotations

from functools import lru_cache

import numpy as np
from numpy.typing import NDArray

EDGE = 0.120  #: triangle and square edge, metres (Fig. 3)
POST_HEIGHT = 0.060  #: the fifth mark stands this far proud of the plate
#: The triangle turned so that one vertex points along the plate x axis, which is the
#: horizontal tilt direction. DESIGN §4: that is the orientation in which the SCARA camera
#: arm's J goes singular on the cylinder; turned 30° it does not.
TRIANGLE_ANGLE = 0.0

_TRIANGLE_RADII = (0.0080, 0.0115, 0.0160)
_SQUARE_RADII = (0.0070, 0.0095, 0.0155, 0.0190)
_CENTRE_RADIUS = 0.0120

LAYOUTS = (3, 4, 5)


def _check(n: int) -> None:
    if n not in LAYOUTS:
        raise ValueError(f"the paper's plates carry 3, 4 or 5 marks, got {n!r}")


def plate_marks(n: int, triangle_angle: float = TRIANGLE_ANGLE) -> NDArray[np.float64]:
    """Mark centres (n, 3) in metres in the plate frame for the plates of Fig. 3.

    n = 3: an equilateral triangle with 120 mm edges, centred on its circumcentre.
    n = 4: a square with 120 mm edges. n = 5: the square plus its centre raised 60 mm.
    """
    _check(n)
    return _plate_marks(n, float(triangle_angle)).copy()


@lru_cache(maxsize=16)
def _plate_marks(n: int, triangle_angle: float) -> NDArray[np.float64]:
    if n == 3:
        r = EDGE / np.sqrt(3.0)  # circumradius, 69.28 mm
        a = triangle_angle + np.radians([0.0, 120.0, 240.0])
        return np.stack([r * np.cos(a), r * np.sin(a), np.zeros(3)], axis=1)
    h = EDGE / 2.0
    square = np.array([[h, h, 0.0], [-h, h, 0.0], [-h, -h, 0.0], [h, -h, 0.0]])
    if n == 4:
        return square
    return np.vstack([square, [0.0, 0.0, POST_HEIGHT]])


def mark_radii(n: int) -> NDArray[np.float64]:
    """Each mark's radius (n,) in metres; all differ so that marks can be identified."""
    _check(n)
    if n == 3:
        return np.array(_TRIANGLE_RADII)
    radii = np.array(_SQUARE_RADII)
    return radii if n == 4 else np.append(radii, _CENTRE_RADIUS)
