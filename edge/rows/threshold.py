"""Step 1: threshold the row mask (with hysteresis) and area-resize it to the working height."""

from __future__ import annotations

import math

import cv2
import numpy as np

from edge.config import RowsConfig
from edge.rows.row import _FLOAT_TOL, MaskError


def binarize(mask: np.ndarray, threshold: float = 0.5, name: str = "mask") -> np.ndarray:
    """The on pixels of a row mask.

    Parameters
    ----------
    mask : (H, W) or (H, W, 1) ndarray
        bool (as is); uint8 (values > threshold x 255 for 0..255 masks, >= 1 for 0/1 masks, max <= 1);
        or float probabilities in [0, 1] (to 1e-3), on where > threshold.
    threshold : float, optional
        In (0, 1).
    name : str, optional
        Names the mask in error messages.

    Returns
    -------
    on : (H, W) ndarray of bool

    Raises
    ------
    MaskError
        Not an array, not 2-D, empty, NaN/infinite, out of [0, 1], a bad threshold or dtype.

    Examples
    --------
    >>> import numpy as np
    >>> from edge.rows import binarize
    >>> binarize(np.array([[0.2, 0.7]], np.float32), 0.5).tolist()
    [[False, True]]
    >>> binarize(np.array([[0, 200]], np.uint8), 0.5).tolist()
    [[False, True]]
    """
    if not isinstance(mask, np.ndarray):
        raise MaskError(f"{name}: expected a numpy array, got {type(mask).__name__}")
    if not (isinstance(threshold, (int, float)) and 0.0 < float(threshold) < 1.0):
        raise MaskError(f"{name}: threshold must be in (0, 1), got {threshold!r}")
    if mask.ndim == 3 and mask.shape[2] == 1:
        mask = mask[:, :, 0]
    if mask.ndim != 2:
        raise MaskError(f"{name}: expected a 2-D (H, W) mask, got shape {mask.shape}")
    if mask.shape[0] == 0 or mask.shape[1] == 0:
        raise MaskError(f"{name}: empty mask, shape {mask.shape}")
    if mask.dtype == np.bool_:
        return mask
    if mask.dtype == np.uint8:
        if int(mask.max()) <= 1:
            return mask >= 1
        return mask > threshold * 255.0
    if mask.dtype in (np.float16, np.float32, np.float64):
        # the range in the mask's own dtype: a float64 value beyond float32 is out of range, not "infinite"
        lo, hi = float(np.min(mask)), float(np.max(mask))
        if not (math.isfinite(lo) and math.isfinite(hi)):
            raise MaskError(f"{name}: float mask contains NaN or infinity")
        if lo < -_FLOAT_TOL or hi > 1.0 + _FLOAT_TOL:
            raise MaskError(f"{name}: float masks must be probabilities in [0, 1], got range [{lo:g}, {hi:g}]")
        return mask.astype(np.float32, copy=False) > threshold
    raise MaskError(f"{name}: unsupported dtype {mask.dtype} (expected uint8, bool or float probabilities)")


def _weights(mask: np.ndarray) -> np.ndarray:
    """(H, W) float32 mask strength in [0, 1] (probabilities as they are; uint8 / bool scaled)."""
    if mask.ndim == 3:
        mask = mask[:, :, 0]
    if mask.dtype == np.bool_:
        return mask.astype(np.float32)
    if mask.dtype == np.uint8:
        return mask.astype(np.float32) * (1.0 if int(mask.max()) <= 1 else 1.0 / 255.0)
    return mask.astype(np.float32, copy=False)  # binarize checked the range (to 1e-3): no copy needed


def _work_maps(mask: np.ndarray, binary: np.ndarray, threshold: float, cfg: RowsConfig
               ) -> tuple[np.ndarray, np.ndarray, np.ndarray, float, float]:
    """(on mask, weights, strength, sx, sy) at the working size.

    on: pixels above the threshold plus, by hysteresis, the blobs above ``low_threshold_ratio`` x the
    threshold that touch one (the faint flanks and bridges of a probabilistic row); weights: the mask
    strength there (probability, or area coverage for hard masks), 0 elsewhere; strength: the mask
    strength everywhere (in [0, 1])."""
    h, w = binary.shape
    hw = min(int(cfg.work_height), h)
    ww = max(1, int(round(w * hw / h))) if hw < h else w
    sx, sy = ww / w, hw / h
    weight = _weights(mask)
    is_soft = mask.dtype in (np.float16, np.float32, np.float64) or (mask.dtype == np.uint8 and int(mask.max()) > 1)
    low_ratio = cfg.low_threshold_ratio if is_soft else 1.0
    if (hw, ww) == (h, w):
        strong, wmap = binary, weight
    else:
        strong = _area_on(binary, hw, ww)
        wmap = cv2.resize(weight, (ww, hw), interpolation=cv2.INTER_AREA)
    # weight is the mask scaled to [0, 1]; the low level is taken at the working size
    low = (wmap > threshold * low_ratio) | strong if low_ratio < 1.0 else strong
    if low_ratio < 1.0 and low.any():
        n, lab = cv2.connectedComponents(low.view(np.uint8), connectivity=8)
        if n <= 256:  # the usual case: byte labels, so a histogram and a table look-up do the work
            lab8 = lab.astype(np.uint8)
            hit = cv2.calcHist([lab8], [0], strong.view(np.uint8), [256], [0, 256]).ravel() > 0
            hit[0] = False
            on = cv2.LUT(lab8, hit.astype(np.uint8)).view(np.bool_)
        else:
            keep = np.zeros(n, bool)
            keep[lab[strong]] = True
            keep[0] = False
            on = keep[lab]
    else:
        on = strong
    strength = wmap
    wmap = np.maximum(wmap, np.float32(1e-3))  # a copy: the caller's mask is never written
    np.multiply(wmap, on, out=wmap)  # 0 off the on pixels (the same values as setting them to 0)
    return on, wmap, strength, sx, sy


def _area_on(binary: np.ndarray, hw: int, ww: int) -> np.ndarray:
    small = cv2.resize(binary.view(np.uint8) * np.uint8(255), (ww, hw), interpolation=cv2.INTER_AREA)
    return small > 63  # a quarter of the working pixel's area: thin lines survive the reduction
