"""Rendered frames on a real field's surface: the render's geometry, leaves and light, a real frame's soil and plants.

The renderer's frames have exact labels and any geometry (crop, spacing, mount, canopy), but their look is
stylised: saturated flat-shaded leaves on a reddish procedural soil. ``retone`` keeps a frame's geometry, leaves
and light and gives it a real reference frame's surface: the reference's soil, with its plants painted out (soil
copied from beside them), replaces the render's soil under the render's own shading (a median-filtered luminance
over its sunlit level, so cast shadows keep their edges), and the render's leaf pixels take the reference's plant
colours (mean and spread per CIE L*a*b* channel, Reinhard et al. 2001). Vegetation on both sides is excess green
over Otsu's threshold (``lab.baseline.excess_green``); a sky (a bluish region touching the top border) is left as
rendered. Used by ``edge-suite``'s ``soil:*`` conditions (references: the val images) and by ``python -m
export.retone`` (training sets; references: the train images).

Examples
--------
>>> import numpy as np
>>> render = np.full((64, 64, 3), (40, 60, 120), np.uint8); render[:, 28:36] = (30, 200, 60)
>>> real = np.full((64, 64, 3), (110, 115, 120), np.uint8); real[:, 10:14] = (40, 170, 150)
>>> out = retone(render, real)
>>> bool(abs(int(out[5, 5, 0]) - 110) < 12), bool(out[5, 32, 1] > out[5, 32, 0])
(True, True)
"""

from __future__ import annotations

import cv2
import numpy as np

from lab.baseline import excess_green

MAX_COVER = 0.3  # references whose plants cover more of the frame are not used: their painted-out soil is mostly copies


_SHADE_KERNEL = 15  # px at 512: the median filter that takes the soil's texture out of the render's luminance


def vegetation(bgr: np.ndarray, min_exg: float = 0.06) -> np.ndarray:
    """(H, W, 3) BGR uint8 -> (H, W) bool plant pixels: excess green over Otsu's threshold and over ``min_exg``
    (so a frame with hardly any plants does not split its soil in two), specks opened out."""
    exg = excess_green(bgr)
    u8 = cv2.normalize(exg, None, 0, 255, cv2.NORM_MINMAX).astype(np.uint8)
    _, veg = cv2.threshold(u8, 0, 255, cv2.THRESH_BINARY + cv2.THRESH_OTSU)
    veg[exg <= min_exg] = 0
    veg = cv2.morphologyEx(veg, cv2.MORPH_OPEN, cv2.getStructuringElement(cv2.MORPH_ELLIPSE, (3, 3)))
    return veg > 0


def sky(bgr: np.ndarray) -> np.ndarray:
    """(H, W) bool: the bright bluish region connected to the top border (a rendered horizon's sky), else empty."""
    f = bgr.astype(np.int16)
    blue = (f[..., 0] > f[..., 2] + 15) & (f[..., 0] >= f[..., 1]) & (f[..., 0] > 110)
    n, lab = cv2.connectedComponents(blue.astype(np.uint8), connectivity=4)
    top = np.unique(lab[0][blue[0]])
    return np.isin(lab, top[top > 0]) if n > 1 else np.zeros(blue.shape, bool)


def painted_soil(real: np.ndarray, veg: np.ndarray) -> np.ndarray:
    """``real`` (H, W, 3) BGR uint8 with its plant pixels ``veg`` (and a 2 px margin) painted out with soil: each
    hole pixel takes the first soil pixel of the same image at a few shifts (sideways first, then along the rows),
    the rest Telea inpainting; then every pixel greener than the soil's median (CIE a*) is set to that median, so
    no trace of the reference's own rows is left where the render's labels do not put one."""
    hole = cv2.dilate(veg.astype(np.uint8), np.ones((5, 5), np.uint8)) > 0
    out, todo = real.copy(), hole.copy()
    for dx, dy in ((23, 0), (-23, 0), (47, 0), (-47, 0), (0, 31), (0, -31), (71, 17), (-71, -17)):
        src = np.roll(real, (dy, dx), axis=(0, 1))
        ok = todo & ~np.roll(hole, (dy, dx), axis=(0, 1))
        out[ok] = src[ok]
        todo &= ~ok
    if todo.any():
        out = cv2.inpaint(out, todo.astype(np.uint8) * 255, 5, cv2.INPAINT_TELEA)
    lab = cv2.cvtColor(out, cv2.COLOR_BGR2LAB)
    a = lab[..., 1]
    med = np.uint8(np.median(a[~hole])) if (~hole).any() else np.uint8(128)
    lab[..., 1] = np.maximum(a, med)
    return cv2.cvtColor(lab, cv2.COLOR_LAB2BGR)


def _lab_stats(lab: np.ndarray, pick: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    px = lab[pick].reshape(-1, 3)
    return px.mean(axis=0), px.std(axis=0) + 1e-3


def retone(render: np.ndarray, real: np.ndarray, min_plant_px: int = 50) -> np.ndarray:
    """``render`` (H, W, 3) BGR uint8 with ``real``'s soil (painted out, under the render's shading) and plant colours.

    ``real`` is resized to the render's size (and may be flipped by the caller). Leaves keep their shape and shading
    (their L*a*b* values are moved to the real plants' mean and spread, the spread ratio held to 0.5-2); soil pixels
    become the real soil (its green painted out) times the render's soil shading over its sunlit level; sky pixels are kept.
    """
    if render.ndim != 3 or render.shape[2] != 3 or render.dtype != np.uint8:
        raise ValueError(f"expected (H, W, 3) uint8 BGR, got {render.shape} {render.dtype}")
    h, w = render.shape[:2]
    real = cv2.resize(real, (w, h), interpolation=cv2.INTER_AREA) if real.shape[:2] != (h, w) else real
    veg_r, veg_t, keep = vegetation(render), vegetation(real), sky(render)
    soil_r = ~veg_r & ~keep

    lum = cv2.cvtColor(render, cv2.COLOR_BGR2GRAY)
    shade = cv2.medianBlur(lum, _SHADE_KERNEL).astype(np.float32)
    lit = float(np.percentile(shade[soil_r], 80)) if soil_r.any() else 255.0  # the sunlit soil's level
    shade = np.clip(shade / max(lit, 1.0), 0.05, 1.3)
    soil = np.clip(painted_soil(real, veg_t).astype(np.float32) * shade[..., None], 0, 255)

    leaves = render.astype(np.float32)
    if veg_r.sum() >= min_plant_px and veg_t.sum() >= min_plant_px:
        lab_r = cv2.cvtColor(render, cv2.COLOR_BGR2LAB).astype(np.float32)
        mu_r, sd_r = _lab_stats(lab_r, veg_r)
        mu_t, sd_t = _lab_stats(cv2.cvtColor(real, cv2.COLOR_BGR2LAB).astype(np.float32), veg_t)
        moved = (lab_r - mu_r) * np.clip(sd_t / sd_r, 0.5, 2.0) + mu_t
        leaves = cv2.cvtColor(np.clip(moved, 0, 255).astype(np.uint8), cv2.COLOR_LAB2BGR).astype(np.float32)

    alpha = cv2.GaussianBlur(veg_r.astype(np.float32), (0, 0), 0.8)[..., None]
    out = alpha * leaves + (1 - alpha) * soil
    out[keep] = render[keep]
    return np.clip(out + 0.5, 0, 255).astype(np.uint8)


def references(images: list[np.ndarray], max_cover: float = MAX_COVER) -> list[int]:
    """Indices of the ``images`` (BGR uint8) whose plants cover at most ``max_cover`` of the frame."""
    return [i for i, im in enumerate(images) if vegetation(im).mean() <= max_cover]

