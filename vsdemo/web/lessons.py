"""The Guide tab: four short lessons, each saying what to do and what to watch.

Every lesson carries the parameter set that starts it; the Guide's "Set up" button sends
those through ``ServoLoop.set`` (clamped like any other change) and resets the loop.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any

from ..features import cylinder_tilt_deg
from ..marks import EDGE, POST_HEIGHT

#: Circumradius of the 120 mm triangle: the singular cylinder's radius (Fig. 2).
CYLINDER_RADIUS_M = EDGE / 3**0.5


@dataclass(frozen=True)
class Lesson:
    title: str
    markdown: str  #: what to do, what to watch
    setup: dict[str, Any] = field(default_factory=dict)  #: parameters for loop.set
    trigger: str | None = None  #: a scripted motion to start after the reset


def lessons(distance_m: float = 1.0) -> tuple[Lesson, ...]:
    """The four lessons; the geometric numbers in the text are computed, not typed in."""
    r_mm = CYLINDER_RADIUS_M * 1000
    tilt = cylinder_tilt_deg(CYLINDER_RADIUS_M, distance_m)
    return (
        Lesson(
            "1 · Find the singular cylinder (3 marks)",
            f"""
**Do.** Press *Set up* (3 marks, left camera only). Click the **camera tilt** slider and
step it down with the arrow keys (0.05° per press) from 8° through 0° to −8°.

**Watch.** Tilt moves the camera *centre* around the plate. Three marks make the image
Jacobian L singular whenever that centre is on the **cylinder** through the marks, along
the plate normal (Fig. 2), whatever way the camera points. Its radius is the triangle's
circumradius, {r_mm:.1f} mm, so at {distance_m:.2f} m it is met at
asin({r_mm:.1f}/{distance_m * 1000:.0f}) = **±{tilt:.2f}°**. The readout *camera ↔
singular cylinder* passes 0 and the cylinder in the 3D view turns red.

β_min(L) drops to 0 on **both** sides. β_min(J) drops only at
**+{tilt:.2f}°**: J = L·ᶜJ_ARM is singular only if L's lost direction is a motion the SCARA
arm can make (three translations and a yaw). At 0°, on the axis, nothing is singular: only
the cylinder's surface is. The *Plots* tab draws both curves against tilt.

Then set **features used** to `both`: the right camera sits 120 mm away, off the cylinder,
and the stacked J stays regular. Redundant features remove the singularity (eq. 14).
""",
            setup={
                "marks": 3,
                "features": "left",
                "tilt_deg": 8.0,
                "distance_m": distance_m,
                "law": "transpose-desired",
            },
        ),
        Lesson(
            "2 · Why 4 marks are sluggish",
            f"""
**Do.** Press *Set up*: 4 marks, the paper's law θ̇ = −K·J_dᵀ(ξ − ξ_d), and a **vertical
step** of the plate by 120 mm. Watch the *Plots* tab. Then choose 5 marks and press
**Vertical step 120 mm** again.

**Watch.** Each singular direction of J decays at its own rate. With the loop's constant
K = k·(J_dᵀJ_d + μ²I)⁻¹ (positive definite, eq. 16) the slowest rate is
k·β²/(β² + μ²), β = β_min(J_d): **τ = (β² + μ²)/(k·β²)**, which is
1/(K·β_min²) once β ≪ μ. The readout *slowest mode τ* shows it. Four coplanar
marks give a small β: the 3D error creeps back for many seconds (Fig. 9). The fifth
mark, on a {POST_HEIGHT * 1000:.0f} mm post, decouples translation from rotation: β grows
about threefold and τ drops several-fold (Fig. 10).

Then try a `pinv-*` law: every mode decays at the rate K, but raise **pixel noise σ** and
the camera shakes: noise is amplified by up to ER = 1/β_min (eq. 12).
""",
            setup={
                "marks": 4,
                "features": "both",
                "law": "transpose-desired",
                "tilt_deg": 8.0,
                "distance_m": 1.0,
                "noise_px": 0.0,
            },
            trigger="vertical-step",
        ),
        Lesson(
            "3 · Stereo depth vs desired depth",
            """
**Do.** Press *Set up*: 5 marks, depth from **stereo**, and the law `pinv-current`, which
uses the Jacobian at the *current* pose (so depth matters). Move **camera distance** from
1.00 to 0.80 m and watch the 3D-error plot. Press *Reset*, choose **depth source**
`desired`, and repeat; then `true`, the reference.

**Watch.** Eq. (6) needs each mark's depth Z. Stereo triangulates it from both images at
every frame, so its J is the exact one wherever the camera is: the response is the same as
with `true`. `desired` freezes Z at the goal: while the camera is still 200 mm off in
depth, J's translation columns are wrong by a quarter. Here the effect is real but small
(measured: 5 mm reached after 1.78 s instead of 1.65 s, 24 mm instead of 20 mm of error
after 1 s), because depths vary only about ±20 % in this workspace; the paper's point
grows with the distance from the goal.
With the paper's law `transpose-desired`, J_d is computed once at the goal and the depth
of the current view never enters: all three choices give the same response. Try it.
""",
            setup={
                "marks": 5,
                "features": "both",
                "depth": "stereo",
                "law": "pinv-current",
                "tilt_deg": 8.0,
                "distance_m": 1.0,
            },
        ),
        Lesson(
            "4 · The robot's own singularity",
            """
**Do.** Press *Set up*, then lower **camera distance** step by step from 1.00 m toward
0.74 m, watching the camera arm in the 3D view and the readouts.

**Watch.** A closer goal makes the SCARA camera arm reach further: its elbow θ₂ opens
toward 0° (straight). There ᶜJ_ARM loses rank, and J = L·ᶜJ_ARM (eq. 5) with it:
β_min(J) falls while β_min(L), the image part alone, keeps *rising*
as the plate grows in the image. The marks are fine, the robot is not. Below about
0.73 m the goal is out of reach: the slider snaps back to the last reachable goal and the
status says so. This is why the paper keeps the
motion inside a non-singular operation region M_θ (eq. 3).
""",
            setup={
                "marks": 5,
                "features": "both",
                "distance_m": 1.0,
                "law": "transpose-desired",
                "tilt_deg": 8.0,
            },
        ),
    )
