"""``vsdemo bench``: median stage timings and closed-loop rates. Timings live here, never in
unit tests: these machines have 2 noisy cores, so every figure is a median.
"""

from __future__ import annotations

import time
from collections.abc import Callable
from typing import Any

import numpy as np

from .control import get_law
from .detect import detect_marks
from .goal import stacked_jacobian
from .kinematics import CAMERAS as CAMS
from .loop import ServoLoop
from .params import Params
from .stereo import stereo_depths

TARGET_RENDERED_HZ = 60.0
TARGET_ANALYTIC_RTF = 50.0


def _median_ms(fn: Callable[[], Any], repeats: int) -> float:
    times = []
    for _ in range(repeats):
        t0 = time.perf_counter()
        fn()
        times.append(time.perf_counter() - t0)
    return 1000.0 * float(np.median(times))


def _loop_rate(camera: str, seconds: float) -> tuple[float, float]:
    # Headless, as `vsdemo run` and the experiments run it: analytic mode draws no images.
    loop = ServoLoop(params=Params(camera=camera, marks=5), images=False)
    try:
        loop.step()  # warm-up: renderer creation, caches
        n = max(10, int(seconds * loop.params.vision_hz))
        per_step = []
        for _ in range(n):
            t0 = time.perf_counter()
            loop.step()
            per_step.append(time.perf_counter() - t0)
        med = float(np.median(per_step))
        return 1.0 / med, (1.0 / loop.params.vision_hz) / med
    finally:
        loop.stop()


def run_bench(seconds: float = 3.0, repeats: int = 60) -> dict[str, Any]:
    """Median per-stage milliseconds, loop Hz and real-time factors for both camera modes."""
    loop = ServoLoop(params=Params(camera="rendered", marks=5))
    plant = loop.plant
    try:
        period = 1.0 / loop.params.vision_hz
        images = plant.render()
        n = loop.params.marks
        detected = [detect_marks(img, n) for img in images]
        xi = {cam: d[0] for cam, d in zip(CAMS, detected, strict=True)}
        q = plant.q
        poses = [plant.kin.camera_pose(q, c) for c in CAMS]
        Z = {c: loop.view.Z_d[c] for c in CAMS}
        law = get_law(loop.params.law)
        f = plant.K[0, 0]
        e = np.concatenate([xi[c].reshape(-1) for c in CAMS]) / f

        def jacobian_and_control() -> None:
            J, _ = stacked_jacobian(plant, q, xi, Z, CAMS)
            law(J, loop.view.J_d, e, e, loop.params.gain)

        zeros = np.zeros(len(plant.cam_idx))
        stages = {
            "physics_per_period": _median_ms(lambda: plant.step(zeros, period), repeats),
            "render_both_cameras": _median_ms(plant.render, repeats),
            "detect_both_images": _median_ms(lambda: [detect_marks(i, n) for i in images], repeats),
            "triangulate": _median_ms(
                lambda: stereo_depths(xi["left"], xi["right"], plant.K, plant.K, *poses), repeats
            ),
            "jacobian_and_control": _median_ms(jacobian_and_control, repeats),
        }
    finally:
        loop.stop()
    rendered_hz, rendered_rtf = _loop_rate("rendered", seconds)
    analytic_hz, analytic_rtf = _loop_rate("analytic", seconds)
    return {
        "stages_ms": stages,
        "rendered_loop_hz": rendered_hz,
        "rendered_real_time_factor": rendered_rtf,
        "analytic_loop_hz": analytic_hz,
        "analytic_real_time_factor": analytic_rtf,
        "targets": {
            "rendered_loop_hz": TARGET_RENDERED_HZ,
            "analytic_real_time_factor": TARGET_ANALYTIC_RTF,
        },
    }


def format_bench(r: dict[str, Any]) -> str:
    """A readable table, with the targets and whether each was met."""
    lines = ["stage                       median ms"]
    lines += [f"  {k:<26}{v:8.2f}" for k, v in r["stages_ms"].items()]
    ok_r = "met" if r["rendered_loop_hz"] >= TARGET_RENDERED_HZ else "MISSED"
    ok_a = "met" if r["analytic_real_time_factor"] >= TARGET_ANALYTIC_RTF else "MISSED"
    lines += [
        f"rendered loop  {r['rendered_loop_hz']:7.1f} Hz  "
        f"{r['rendered_real_time_factor']:6.1f}× real time  "
        f"(target ≥ {TARGET_RENDERED_HZ:.0f} Hz: {ok_r})",
        f"analytic loop  {r['analytic_loop_hz']:7.1f} Hz  "
        f"{r['analytic_real_time_factor']:6.1f}× real time  "
        f"(target ≥ {TARGET_ANALYTIC_RTF:.0f}×: {ok_a})",
    ]
    return "\n".join(lines)
