"""Finding the plate's black marks in a camera image (OpenCV), with their identities.

1. Plate mask: the bright region (Otsu threshold), its largest component, holes filled.
2. Marks: dark connected components inside the plate mask. A component that touches the
   image border or the plate-mask border is cut off, so it is reported missing, never
   placed wrongly.
3. Sub-pixel centres: intensity-weighted centroids over each component's slightly dilated
   mask. The weight is ``plate_level - gray`` clipped at 0 (the brief's 255 - gray, shifted
   so the white plate around a mark weighs exactly nothing). The same weights give a
   sub-pixel area, hence each mark's apparent radius.
4. Identity: every mark has its own radius (vsdemo.marks.mark_radii). The found marks,
   sorted by size, are matched to the layout's radii in size order; the match must give one
   consistent pixels-per-metre scale (within ``SCALE_TOLERANCE``) from every mark's radius
   and from the spacings between the marks on the plate plane. When fewer than n marks are
   found, the best order-preserving match must beat the runner-up clearly. With a
   ``scale_hint`` (pixels per metre, f/Z) each mark may instead be named by the nearest
   expected radius. Anything else: all missing.
"""

from __future__ import annotations

from itertools import combinations

import cv2
import numpy as np
from numpy.typing import NDArray

from .marks import mark_radii, plate_marks

Array = NDArray[np.float64]

#: Largest spread of the per-mark scale r_px / r_m accepted as one plate (ratio).
SCALE_TOLERANCE = 1.15
#: A partial match must beat the runner-up by this ratio of scale spreads.
AMBIGUITY_RATIO = 1.5
#: Components smaller than this many pixels are noise.
MIN_AREA_PX = 4.0

_KERNEL = np.ones((3, 3), np.uint8)


def _plate_mask(gray: NDArray[np.uint8]) -> tuple[NDArray[np.uint8] | None, float]:
    """The filled plate mask (uint8 0/1) and the plate's gray level, or (None, 0)."""
    _, bright = cv2.threshold(gray, 0, 1, cv2.THRESH_BINARY + cv2.THRESH_OTSU)
    count, labels, stats, _ = cv2.connectedComponentsWithStats(bright, connectivity=4)
    if count < 2:
        return None, 0.0
    best = 1 + int(np.argmax(stats[1:, cv2.CC_STAT_AREA]))
    comp = (labels == best).astype(np.uint8)
    hist = cv2.calcHist([gray], [0], comp, [256], [0, 256]).ravel()
    level = float(np.argmax(hist))  # the plate's modal gray: edges and shading do not bias it
    contours, _ = cv2.findContours(comp, cv2.RETR_EXTERNAL, cv2.CHAIN_APPROX_SIMPLE)
    filled = np.zeros_like(comp)
    cv2.drawContours(filled, contours, -1, 1, thickness=cv2.FILLED)
    return filled, level


def _components(gray: NDArray[np.uint8]) -> list[tuple[float, float, float]]:
    """(u, v, radius_px) of every whole dark component inside the plate."""
    H, W = gray.shape
    plate, level = _plate_mask(gray)
    if plate is None or level < 40:
        return []
    dark = ((gray < 0.5 * level) & plate.astype(bool)).astype(np.uint8)
    count, labels, stats, _ = cv2.connectedComponentsWithStats(dark, connectivity=8)
    plate_area = float(plate.sum())
    out = []
    for k in range(1, count):
        x, y, w, h, area = stats[k]
        if area < MIN_AREA_PX or area > 0.25 * plate_area:
            continue
        if x <= 0 or y <= 0 or x + w >= W or y + h >= H:
            continue  # cut by the image border
        x0, y0, x1, y1 = x - 2, y - 2, x + w + 2, y + h + 2
        if x0 < 0 or y0 < 0 or x1 > W or y1 > H:
            continue
        m = (labels[y0:y1, x0:x1] == k).astype(np.uint8)
        m = cv2.dilate(m, _KERNEL)
        if (m & (1 - plate[y0:y1, x0:x1])).any():
            continue  # cut by the plate's edge
        wgt = np.clip(level - gray[y0:y1, x0:x1].astype(np.float64), 0.0, None) * m
        s = wgt.sum()
        if s <= 0:
            continue
        vs, us = np.mgrid[y0:y1, x0:x1]
        u = float((wgt * us).sum() / s)
        v = float((wgt * vs).sum() / s)
        out.append((u, v, float(np.sqrt(s / level / np.pi))))
    return out


def _log_spread(values: Array) -> float:
    return float(np.max(values) - np.min(values)) if len(values) else np.inf


def _scales(uv: Array, r_px: Array, ids: NDArray[np.int64], n: int) -> Array:
    """log pixels-per-metre implied by each mark's radius and by each pair's spacing.

    Spacings use only pairs of marks on the plate plane (the raised centre mark shows
    parallax), so a size-order match shifted by one mark, whose radii happen to be in
    nearly the same ratios, is betrayed by the distances between the marks.
    """
    pts = plate_marks(n)[ids]
    radii = mark_radii(n)[ids]
    out = list(np.log(r_px / radii))
    flat = np.abs(pts[:, 2]) < 1e-9
    for a, b in combinations(range(len(ids)), 2):
        if flat[a] and flat[b]:
            d_m = np.linalg.norm(pts[a, :2] - pts[b, :2])
            d_px = np.linalg.norm(uv[a] - uv[b])
            if d_px > 0:
                out.append(np.log(d_px / d_m))
    return np.array(out)


def _identify(uv: Array, r_px: Array, n: int, scale_hint: float | None) -> NDArray[np.int64] | None:
    """Mark id for each component, or None if there is no safe identification."""
    radii = mark_radii(n)
    k = len(r_px)
    tol = np.log(SCALE_TOLERANCE)
    order_c = np.argsort(r_px)
    order_m = np.argsort(radii)
    extra = [] if scale_hint is None else [np.log(scale_hint)]
    if 0 < k <= n:
        # order-preserving matches of the k found marks into the n radii
        costs = []
        for ids in combinations(range(n), k):
            marks = order_m[list(ids)]
            s = np.concatenate([_scales(uv[order_c], r_px[order_c], marks, n), extra])
            costs.append((_log_spread(s), marks))
        costs.sort(key=lambda c: c[0])
        best, marks = costs[0]
        runner = costs[1][0] if len(costs) > 1 else np.inf
        if best < tol and (k == n or runner > AMBIGUITY_RATIO * max(best, 0.02)):
            ids = np.empty(k, dtype=np.int64)
            ids[order_c] = marks
            return ids
    if scale_hint is not None and k > 0:
        # nearest expected radius; a mark id claimed twice goes to the closer component
        expect = scale_hint * radii
        err = np.abs(np.log(r_px[:, None] / expect[None, :]))
        ids = np.argmin(err, axis=1)
        ok = err[np.arange(k), ids] < tol
        for j in np.unique(ids):
            claim = np.flatnonzero((ids == j) & ok)
            if len(claim) > 1:
                keep = claim[np.argmin(err[claim, j])]
                ok[claim[claim != keep]] = False
        return np.where(ok, ids, -1)
    return None


def detect_marks(
    image_rgb: NDArray[np.uint8], n: int, scale_hint: float | None = None
) -> tuple[Array, NDArray[np.bool_]]:
    """Find the n marks of the plate in an RGB (or gray) image.

    Returns ``uv`` (n, 2) float pixels in plate_marks(n) order, NaN where missing, and
    ``visible`` (n,) bool. ``scale_hint`` is the expected pixels per metre on the plate
    (f/Z), used when the marks cannot be named from their sizes alone.
    """
    mark_radii(n)  # raises ValueError unless n is 3, 4 or 5
    img = np.asarray(image_rgb)
    if img.ndim == 3:
        gray = cv2.cvtColor(img, cv2.COLOR_RGB2GRAY)
    elif img.ndim == 2:
        gray = img
    else:
        raise ValueError(f"expected an H×W×3 or H×W image, got shape {img.shape}")
    if gray.dtype != np.uint8:
        raise ValueError(f"expected a uint8 image, got {gray.dtype}")
    uv = np.full((n, 2), np.nan)
    visible = np.zeros(n, dtype=bool)
    comps = _components(gray)
    if not comps:
        return uv, visible
    c = np.array(comps)
    ids = _identify(c[:, :2], c[:, 2], n, scale_hint)
    if ids is None:
        return uv, visible
    for row, j in zip(c, ids, strict=True):
        if j >= 0:
            uv[j] = row[:2]
            visible[j] = True
    return uv, visible
