"""The paper's experiments (§4), run headless on the servo loop, with their metrics.

- ``vertical-step``: at t = 1 s the object arm raises the plate 120 mm; the camera must keep
  the features where they were (Figs. 5–10).
- ``rotation-step``: at t = 1 s the plate turns 10° about the vertical.
- ``tilt-sweep``: β_min(J_d) against the camera tilt for 3, 4 and 5 marks, no loop.
"""

from __future__ import annotations

import json
import os
import tempfile
import threading
import time
from collections.abc import Callable, Iterable
from dataclasses import dataclass, field, replace
from functools import lru_cache
from pathlib import Path
from typing import Any

import numpy as np
from numpy.typing import NDArray

from .features import cylinder_tilt_deg, singular_cylinder
from .goal import desired_view
from .loop import ServoLoop
from .marks import plate_marks
from .params import Params
from .plant import Plant

Array = NDArray[np.float64]
STEP_AT_S = 1.0  #: the object moves at this time
SETTLE_MM = 5.0  #: the paper's accuracy band (Fig. 10)


@dataclass
class RunResult:
    """One run: its summary (the JSON of ``vsdemo run``) and its time series."""

    summary: dict[str, Any]
    series: dict[str, Array] = field(default_factory=dict)


def settle_time(t: Array, err_mm: Array, t0: float, band: float = SETTLE_MM) -> float | None:
    """Time after ``t0`` from which ``err_mm`` stays within ``band``; None if it never does."""
    after = t >= t0
    outside = np.flatnonzero(after & ~(err_mm <= band))
    if outside.size == 0:
        return 0.0
    last = outside[-1]
    if last == len(t) - 1:
        return None
    return float(t[last + 1] - t0)


def run_experiment(
    experiment: str,
    params: Params | None = None,
    *,
    duration: float = 10.0,
    seed: int = 0,
    scene: str = "dual_arm",
    progress: Callable[[float], None] | None = None,
) -> RunResult:
    """Run a step experiment synchronously and measure it."""
    if experiment not in ("vertical-step", "rotation-step"):
        raise ValueError(f"run_experiment runs vertical-step or rotation-step, not {experiment!r}")
    params = params or Params()
    loop = ServoLoop(scene, params, seed=seed, images=False)
    try:
        return _run(loop, experiment, duration, progress)
    finally:
        loop.stop()


def _run(
    loop: ServoLoop,
    experiment: str,
    duration: float,
    progress: Callable[[float], None] | None,
) -> RunResult:
    p = loop.params
    # Physics runs in whole 1 ms substeps, so a period may be 33 ms rather than 1/30 s:
    # count time, not iterations.
    t_end = loop.plant.time + duration - 1e-9
    n_steps = round(duration * p.vision_hz)
    rows: dict[str, list] = {k: [] for k in ("t", "xi", "xi_d", "err", "img", "beta", "lost")}
    triggered = False
    wall0 = time.perf_counter()
    k = 0
    while loop.plant.time < t_end:
        k += 1
        if not triggered and loop.plant.time >= STEP_AT_S - 1e-9:
            loop.trigger(experiment)
            triggered = True
        s = loop.step()
        rows["t"].append(s.t)
        rows["xi"].append(s.xi["left"].reshape(-1))
        rows["xi_d"].append(s.xi_d["left"].reshape(-1))
        rows["err"].append(s.position_error_mm)
        rows["img"].append(s.image_error_px)
        rows["beta"].append(s.beta_min_J)
        rows["lost"].append(s.status == "marks lost")
        if progress is not None and k % 30 == 0:
            progress(min(k / n_steps, 1.0))
    wall = time.perf_counter() - wall0
    series = {k: np.asarray(v, dtype=float) for k, v in rows.items()}
    err = np.linalg.norm(series["err"], axis=1)
    t = series["t"]
    settle = settle_time(t, err, STEP_AT_S)
    final_img = float(series["img"][-1])
    summary = {
        "experiment": experiment,
        "scene": loop.scene_path.stem,
        "marks": p.marks,
        "law": p.law,
        "depth": p.depth,
        "camera": p.camera,
        "features": p.features,
        "gain": p.gain,
        "tilt_deg": p.tilt_deg,
        "noise_px": p.noise_px,
        "duration_s": float(t[-1]),
        "beta_min_desired": loop.view.beta_min_J_d,
        "settle_time_s": settle,
        "final_image_error_px": final_img,
        "final_position_error_mm": float(err[-1]),
        "max_position_error_mm": float(np.nanmax(err)),
        "marks_lost_frames": int(series["lost"].sum()),
        "converged": bool(err[-1] < SETTLE_MM and np.isfinite(final_img) and final_img < 1.0),
        "loop_rate_hz": len(t) / wall,
        "real_time_factor": float(t[-1] - t[0] + 1.0 / p.vision_hz) / wall,
    }
    return RunResult(summary, series)


def noise_jitter(params: Params, seconds: float = 10.0, seed: int = 0) -> float:
    """RMS 3D camera error (mm) when holding the goal under ``params.noise_px`` of image
    noise, over the second half of ``seconds``: how much noise reaches the pose (eq. 12)."""
    loop = ServoLoop(params=params, seed=seed, images=False)
    try:
        errs = [
            loop.step().position_error_norm_mm for _ in range(round(seconds * params.vision_hz))
        ]
    finally:
        loop.stop()
    tail = np.asarray(errs[len(errs) // 2 :])
    return float(np.sqrt(np.mean(tail**2)))


@lru_cache(maxsize=4)
def _sweep_plant(scene: str) -> Plant:
    # A plant of its own: Pinocchio data is not shared with a running loop's thread.
    return Plant(scene)


_SWEEP_LOCK = threading.Lock()  # the cached plants are shared by every caller


def tilt_sweep(
    scene_or_loop: str | ServoLoop,
    marks: int,
    distance_m: float = 1.0,
    tilts_deg: Iterable[float] = tuple(np.arange(-15.0, 15.01, 0.25)),
    features: str = "left",
    *,
    with_L: bool = False,
) -> Array | tuple[Array, Array]:
    """β_min(J_d) at the desired pose for each tilt, normalised units; NaN out of reach.

    No loop runs. With ``with_L`` also β_min(L_d), the camera-space conditioning, so that the
    arm's own share of a dip can be told from the camera's.
    """
    scene = str(scene_or_loop.scene_path) if isinstance(scene_or_loop, ServoLoop) else scene_or_loop
    base = Params(marks=marks, distance_m=distance_m, features=features)
    beta_J, beta_L = [], []
    with _SWEEP_LOCK:
        plant = _sweep_plant(scene)
        for tilt in tilts_deg:
            view = desired_view(plant, plant.q_nominal, replace(base, tilt_deg=float(tilt)))
            beta_J.append(view.beta_min_J_d if view.reachable else np.nan)
            beta_L.append(view.beta_min_L_d if view.reachable else np.nan)
    return (np.asarray(beta_J), np.asarray(beta_L)) if with_L else np.asarray(beta_J)


def cylinder_angle_deg(distance_m: float = 1.0) -> float:
    """Tilt at which the left camera centre meets the 3-mark singular cylinder (Fig. 2)."""
    return cylinder_tilt_deg(singular_cylinder(plate_marks(3))[2], distance_m)


def write_atomic(path: Path, text: str) -> None:
    """Write a file so readers never see it half written."""
    path.parent.mkdir(parents=True, exist_ok=True)
    fd, tmp = tempfile.mkstemp(dir=path.parent, prefix=f".{path.name}.")
    with os.fdopen(fd, "w") as fh:
        fh.write(text)
    os.replace(tmp, path)


def write_outputs(result: RunResult, out_dir: Path) -> None:
    """``timeseries.csv`` and ``summary.json`` in ``out_dir``, each written atomically."""
    s = result.series
    n = s["xi"].shape[1] // 2
    header = ["t_s", "ex_mm", "ey_mm", "ez_mm", "image_error_px", "beta_min_J"]
    header += [f"{a}{i}_px" for i in range(n) for a in ("u", "v")]
    header += [f"{a}{i}_d_px" for i in range(n) for a in ("u", "v")]
    table = np.column_stack([s["t"], s["err"], s["img"], s["beta"], s["xi"], s["xi_d"]])
    lines = [",".join(header)] + [",".join(f"{x:.6g}" for x in row) for row in table]
    write_atomic(out_dir / "timeseries.csv", "\n".join(lines) + "\n")
    write_atomic(out_dir / "summary.json", json.dumps(result.summary, indent=2) + "\n")
