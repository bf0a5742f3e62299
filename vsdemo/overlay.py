"""Camera-image overlays for the web UI: detected marks, desired marks and feature trails.

Pure OpenCV + numpy. Images are H×W×3 uint8 in RGB order (as MuJoCo renders them); colours
below are RGB. The drawing follows the paper's image-plane figures (Figs. 5–7): each mark has
its own colour, a circle and its id where it is seen now, a cross where it should be, and a
fading trail of where it has been over the last few seconds.
"""

from __future__ import annotations

from collections.abc import Sequence

import cv2
import numpy as np
from numpy.typing import ArrayLike, NDArray

Image = NDArray[np.uint8]

#: One colour per mark id (RGB), shared by the overlays, the 3D marks and the plots.
MARK_COLORS: tuple[tuple[int, int, int], ...] = (
    (230, 57, 70),  # 0 red
    (42, 157, 143),  # 1 teal
    (69, 123, 235),  # 2 blue
    (244, 162, 97),  # 3 orange
    (176, 92, 214),  # 4 violet
)
#: Hex versions, for HTML and uPlot.
MARK_HEX: tuple[str, ...] = tuple("#{:02x}{:02x}{:02x}".format(*c) for c in MARK_COLORS)

_FONT = cv2.FONT_HERSHEY_SIMPLEX


def mark_color(i: int) -> tuple[int, int, int]:
    """The RGB colour of mark ``i``."""
    return MARK_COLORS[i % len(MARK_COLORS)]


def _pt(uv: ArrayLike, scale: float) -> tuple[int, int]:
    u, v = np.asarray(uv, dtype=float)
    # Sub-pixel drawing: OpenCV's `shift` argument takes fixed-point coordinates.
    return round(u * scale * 16), round(v * scale * 16)


def _mix(color: tuple[int, int, int], k: float, base: int = 128) -> tuple[int, int, int]:
    """``color`` blended toward gray by (1 − k); k in [0, 1]."""
    return tuple(int(base + (c - base) * k) for c in color)  # type: ignore[return-value]


def draw_trails(img: Image, trail: NDArray[np.float64], scale: float = 1.0) -> None:
    """Draw per-mark polylines of ``trail`` (T, n, 2) px, oldest first, fading with age.

    NaN samples (a mark not seen) break the line. Draws in place.
    """
    if trail.ndim != 3 or trail.shape[0] < 2:
        return
    T, n = trail.shape[:2]
    lw = max(1, round(scale))
    chunks = 6  # fade in a few steps: a handful of polylines per mark, not T lines
    edges = np.linspace(0, T - 1, chunks + 1).round().astype(int)
    for i in range(n):
        color = mark_color(i)
        for c in range(chunks):
            a, b = edges[c], edges[c + 1]
            if b <= a:
                continue
            seg = trail[a : b + 1, i]
            k = 0.25 + 0.75 * (c + 1) / chunks
            ok = np.isfinite(seg).all(axis=1)
            # split at gaps
            runs = np.split(seg, np.flatnonzero(~ok))
            for run in runs:
                run = run[np.isfinite(run).all(axis=1)]
                if len(run) < 2:
                    continue
                pts = np.round(run * scale * 16).astype(np.int32).reshape(-1, 1, 2)
                cv2.polylines(img, [pts], False, _mix(color, k), lw, cv2.LINE_AA, shift=4)


def draw_overlay(
    image: ArrayLike,
    xi: ArrayLike,
    xi_d: ArrayLike,
    visible: ArrayLike | None = None,
    trail: ArrayLike | None = None,
    *,
    title: str | None = None,
    used: bool = True,
    scale: float = 1.0,
) -> Image:
    """A copy of ``image`` with the marks drawn on it.

    Args:
        image: H×W×3 uint8 RGB camera image (not modified).
        xi: measured marks (n, 2) px; NaN rows are marks not found.
        xi_d: desired marks (n, 2) px, drawn as crosses.
        visible: (n,) which marks were found; defaults to the finite rows of ``xi``.
        trail: past measured marks (T, n, 2) px, oldest first, drawn as fading lines.
        title: a short label for the top-left corner (e.g. "left").
        used: False greys the label: this camera's marks are not in ξ (features used).
        scale: the output is ``scale`` times the input size (nearest-neighbour upsampling for
            the pixels, anti-aliased vector drawing at full resolution).
    """
    img = np.asarray(image)
    if img.ndim != 3 or img.shape[2] != 3 or img.dtype != np.uint8:
        raise ValueError(f"image must be H×W×3 uint8, got {img.shape} {img.dtype}")
    if scale != 1.0:
        h, w = img.shape[:2]
        out = cv2.resize(img, (round(w * scale), round(h * scale)), interpolation=cv2.INTER_LINEAR)
    else:
        out = img.copy()
    xi = np.atleast_2d(np.asarray(xi, dtype=float))
    xi_d = np.atleast_2d(np.asarray(xi_d, dtype=float))
    if visible is None:
        visible = np.isfinite(xi).all(axis=1)
    visible = np.asarray(visible, dtype=bool)

    if trail is not None:
        draw_trails(out, np.asarray(trail, dtype=float), scale)

    lw = max(1, round(scale))
    arm = round(5 * scale)
    for i, uv in enumerate(xi_d):
        if np.isfinite(uv).all():
            u, v = _pt(uv, scale)
            color = mark_color(i)
            a = arm * 16
            cv2.line(out, (u - a, v), (u + a, v), color, lw, cv2.LINE_AA, shift=4)
            cv2.line(out, (u, v - a), (u, v + a), color, lw, cv2.LINE_AA, shift=4)

    r = round(6 * scale)
    font_scale = 0.35 * scale
    for i, uv in enumerate(xi):
        if i >= len(visible) or not visible[i] or not np.isfinite(uv).all():
            continue
        color = mark_color(i)
        c = _pt(uv, scale)
        cv2.circle(out, c, r * 16, color, lw, cv2.LINE_AA, shift=4)
        tx = int(uv[0] * scale + r + 2)
        ty = int(uv[1] * scale - r)
        cv2.putText(out, str(i), (tx + 1, ty + 1), _FONT, font_scale, (0, 0, 0), lw, cv2.LINE_AA)
        cv2.putText(out, str(i), (tx, ty), _FONT, font_scale, color, lw, cv2.LINE_AA)

    if title:
        label = title if used else f"{title} (not used)"
        color = (255, 255, 255) if used else (170, 170, 170)
        org = (int(4 * scale), int(13 * scale))
        cv2.putText(out, label, org, _FONT, 0.4 * scale, (0, 0, 0), lw + 1, cv2.LINE_AA)
        cv2.putText(out, label, org, _FONT, 0.4 * scale, color, lw, cv2.LINE_AA)
    return out


def trail_from(samples: Sequence[ArrayLike], n: int) -> NDArray[np.float64]:
    """Stack past mark positions into a (T, n, 2) trail, skipping samples of another size.

    ``samples`` are (m, 2) arrays oldest first; only those with m == n (the current number of
    marks) are kept, so a trail never mixes two plate layouts.
    """
    rows = [np.asarray(s, dtype=float) for s in samples]
    rows = [s for s in rows if s.shape == (n, 2)]
    if not rows:
        return np.zeros((0, n, 2))
    return np.stack(rows)
