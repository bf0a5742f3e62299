"""The loop's parameters: one table of ranges and choices that the loop, the CLI and the web
UI all read, so a value is validated and clamped in one place, server-side.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, fields, replace
from typing import Any

from .control import LAWS

DEPTHS = ("stereo", "desired", "true")
CAMERAS = ("rendered", "analytic")
FEATURES = ("both", "left", "right")


@dataclass(frozen=True)
class Spec:
    """A numeric range (lo, hi, step) or a tuple of choices, with a label and a unit."""

    label: str
    lo: float | None = None
    hi: float | None = None
    step: float | None = None
    choices: tuple[Any, ...] | None = None
    unit: str = ""


SPECS: dict[str, Spec] = {
    "gain": Spec("gain K", 0.0, 50.0, 0.1),
    "law": Spec("control law", choices=tuple(LAWS)),
    "depth": Spec("depth source", choices=DEPTHS),
    "marks": Spec("marks", choices=(3, 4, 5)),
    "tilt_deg": Spec("camera tilt", -15.0, 15.0, 0.05, unit="°"),
    "distance_m": Spec("camera distance", 0.70, 1.30, 0.01, unit="m"),
    "noise_px": Spec("pixel noise σ", 0.0, 3.0, 0.05, unit="px"),
    "camera": Spec("camera mode", choices=CAMERAS),
    "features": Spec("features used", choices=FEATURES),
    "vision_hz": Spec("vision rate", 5.0, 120.0, 1.0, unit="Hz"),
    "latency": Spec("one-frame latency", choices=(False, True)),
}

#: Default gains per law family, all in 1/s. For the transpose laws K is the matrix
#: k·(J_dᵀJ_d + μ²I)⁻¹ (control.gain_matrix) and this is its k; for pinv and dls it is the rate.
DEFAULT_GAIN = {"transpose": 10.0, "pinv": 2.0, "dls": 2.0}
#: A discrete loop with rate k at period T is stable for k·T < 2; keep a margin.
GAIN_PER_VISION_HZ = 1.5
EXPERIMENTS = ("vertical-step", "rotation-step", "tilt-sweep")


def default_gain(law: str) -> float:
    """The default K for ``law``."""
    return DEFAULT_GAIN[law.split("-")[0]]


@dataclass(frozen=True)
class Params:
    """Everything a user may change while the loop runs. Names follow the paper."""

    gain: float = None  # type: ignore[assignment]  # None: the law's default_gain
    law: str = "transpose-desired"
    depth: str = "stereo"
    marks: int = 5
    tilt_deg: float = 8.0
    distance_m: float = 1.0
    noise_px: float = 0.0
    camera: str = "analytic"
    features: str = "both"
    vision_hz: float = 30.0
    latency: bool = False

    def __post_init__(self) -> None:
        if self.gain is None:
            object.__setattr__(self, "gain", default_gain(self.law))


class ParamError(ValueError):
    """A parameter value that cannot be read at all (not merely out of range)."""


def coerce(name: str, value: Any) -> Any:
    """One value, validated: numbers are clamped to their range, choices must match.

    Raises ParamError for unknown names, non-numbers and values not among the choices.
    """
    if name not in SPECS:
        raise ParamError(f"unknown parameter {name!r}; known: {', '.join(SPECS)}")
    spec = SPECS[name]
    if spec.choices is not None:
        for choice in spec.choices:
            if isinstance(choice, bool):
                if isinstance(value, bool) or value in (0, 1, "true", "false", "True", "False"):
                    return value in (True, 1, "true", "True")
                continue
            if isinstance(choice, int) and not isinstance(value, bool):
                try:
                    if float(value) == choice:
                        return choice
                except (TypeError, ValueError):
                    continue
            elif value == choice:
                return choice
        raise ParamError(f"{name} must be one of {spec.choices}, got {value!r}")
    try:
        x = float(value)
    except (TypeError, ValueError):
        raise ParamError(f"{name} must be a number, got {value!r}") from None
    if not math.isfinite(x):
        raise ParamError(f"{name} must be finite, got {value!r}")
    assert spec.lo is not None and spec.hi is not None
    return min(max(x, spec.lo), spec.hi)


def updated(params: Params, **changes: Any) -> Params:
    """A copy of ``params`` with ``changes`` validated and clamped."""
    names = {f.name for f in fields(Params)}
    clean = {}
    for name, value in changes.items():
        if name not in names:
            raise ParamError(f"unknown parameter {name!r}; known: {', '.join(sorted(names))}")
        clean[name] = coerce(name, value)
    new = replace(params, **clean)
    top = GAIN_PER_VISION_HZ * new.vision_hz
    return replace(new, gain=top) if new.gain > top else new
