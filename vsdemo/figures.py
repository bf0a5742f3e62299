"""``vsdemo figures``: PNGs reproducing the paper's Figs. 5–10, plus β_min against tilt."""

from __future__ import annotations

from dataclasses import replace
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt
import numpy as np

from .experiments import (
    SETTLE_MM,
    STEP_AT_S,
    cylinder_angle_deg,
    noise_jitter,
    run_experiment,
    tilt_sweep,
)
from .params import Params

MARKS = (3, 4, 5)


def make_figures(out: Path, camera: str = "analytic", duration: float = 30.0) -> list[Path]:
    """Run the vertical step for 3, 4 and 5 marks and write the figures; returns their paths.

    image_plane.png (Figs. 5–7), error_3d.png (Figs. 8–10), beta_min_tilt.png (Fig. 2 and
    eq. 14 along the tilt) and law_comparison.png (speed against accuracy, eq. 12).
    """
    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    runs = {
        n: run_experiment("vertical-step", Params(marks=n, camera=camera), duration=duration)
        for n in MARKS
    }
    paths = []

    fig, axes = plt.subplots(1, 3, figsize=(15, 4), sharey=True)
    for ax, n in zip(axes, MARKS, strict=True):
        s = runs[n].series
        for i in range(n):
            ax.plot(s["t"], s["xi"][:, 2 * i], color="tab:blue", lw=1)
            ax.plot(s["t"], s["xi"][:, 2 * i + 1], color="tab:red", lw=1)
        ax.set_title(f"Figs. 5–7: image plane, {n} marks (left camera)")
        ax.set_xlabel("time [s]")
        ax.axvline(STEP_AT_S, color="grey", ls=":")
    axes[0].set_ylabel("pixel coordinate [px]  (blue u, red v)")
    axes[0].invert_yaxis()
    paths.append(_save(fig, out / "image_plane.png"))

    fig, axes = plt.subplots(1, 3, figsize=(15, 4), sharey=True)
    for ax, n in zip(axes, MARKS, strict=True):
        s, summary = runs[n].series, runs[n].summary
        for k, name in enumerate("xyz"):
            ax.plot(s["t"], s["err"][:, k], label=f"ω{name}")
        ax.axhspan(-SETTLE_MM, SETTLE_MM, color="green", alpha=0.1, label="±5 mm")
        settle = summary["settle_time_s"]
        ax.set_title(
            f"Figs. 8–10: 3D error, {n} marks — settle "
            + ("never" if settle is None else f"{settle:.1f} s")
        )
        ax.set_xlabel("time [s]")
        ax.legend(loc="upper right", fontsize=8)
    axes[0].set_ylabel("camera position error [mm]")
    paths.append(_save(fig, out / "error_3d.png"))

    tilts = np.arange(-15.0, 15.01, 0.1)
    fig, ax = plt.subplots(figsize=(7, 4))
    for n in MARKS:
        ax.semilogy(tilts, tilt_sweep("dual_arm", n, tilts_deg=tilts), label=f"{n} marks")
    # The ideal 6-DOF mount feels the cylinder on both sides; the SCARA arm on one.
    ax.semilogy(
        tilts,
        tilt_sweep("free_camera", 3, tilts_deg=tilts),
        color="tab:blue",
        ls=":",
        label="3 marks, ideal 6-DOF mount",
    )
    for sign in (-1, 1):
        ax.axvline(sign * cylinder_angle_deg(), color="grey", ls="--", lw=1)
    ax.set_xlabel("camera tilt (viewing angle off the plate normal) [°]")
    ax.set_ylabel("β_min(J_d), left camera [normalised units]")
    ax.set_title("β_min against tilt; dashed: the singular cylinder")
    ax.legend()
    paths.append(_save(fig, out / "beta_min_tilt.png"))
    paths.append(_law_comparison(out, camera, duration))
    return paths


def _law_comparison(out: Path, camera: str, duration: float, noise_px: float = 0.3) -> Path:
    """Speed or accuracy: settle time without noise, and steady 3D jitter with noise, for the
    paper's transpose law and the pseudo-inverse, against ER = 1/β_min (eq. 12)."""
    laws = ("transpose-desired", "pinv-current")
    settle, jitter = {}, {}
    for law in laws:
        for n in MARKS:
            p = Params(marks=n, law=law, camera=camera)
            s = run_experiment("vertical-step", p, duration=duration).summary["settle_time_s"]
            settle[law, n] = np.nan if s is None else s
            jitter[law, n] = noise_jitter(replace(p, noise_px=noise_px), min(duration, 10.0))
    fig, (a1, a2) = plt.subplots(1, 2, figsize=(11, 4))
    x = np.arange(len(MARKS))
    for k, law in enumerate(laws):
        a1.bar(x + 0.38 * k, [settle[law, n] for n in MARKS], 0.36, label=law)
        a2.bar(x + 0.38 * k, [jitter[law, n] for n in MARKS], 0.36, label=law)
    for ax in (a1, a2):
        ax.set_xticks(x + 0.19, [f"{n} marks" for n in MARKS])
        ax.legend()
    a1.set_ylabel(f"settle time to 5 mm [s]  (no bar: not in {duration:g} s)")
    a1.set_title("speed: transpose is slow where β_min is small")
    a2.set_ylabel(f"3D error holding the goal, {noise_px} px noise, RMS [mm]")
    a2.set_title("accuracy: noise reaches the pose scaled by ER = 1/β_min")
    return _save(fig, out / "law_comparison.png")


def _save(fig: plt.Figure, path: Path) -> Path:
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return path
