"""Ground-truth rows from a label mask: a simple fit, separate from the row code under test.

A CRDLD label draws each crop row as a white line a few pixels wide, out to the image border. So:

1. threshold the label (uint8 > 127, or bool / 0-1);
2. trace each labelled line bottom-up as a chain of runs of on pixels, one per image row, the run's
   mean x its centre; a run touching runs of two chains (lines meeting near the vanishing point), or
   two runs touching one chain, ends the chains, and what grows out of such a junction is dropped;
3. fit x(y) by least squares: a straight line, or a quadratic where that departs from the line by more
   than ``CURVE_MIN_DEV_PX`` (curved rows); chains shorter than ``MIN_ROWS_FRAC`` of the image height
   are specks, not rows;
4. the row's polyline is the fit sampled every ``STEP_PX`` image rows from the bottom to the top of the
   image, continued along its tangent beyond the component's own extent, and cut where it leaves the
   image through a side (CRDLD draws rows out to the border), ordered near -> far.

No Hough transform, no clustering, no vanishing point, no settings shared with ``edge.rows``.
"""

from __future__ import annotations

import math

import cv2
import numpy as np

from edge.rows import MaskError, Row

MIN_ROWS_FRAC = 0.05    # centres a row needs, share of the image height
CURVE_MIN_DEV_PX = 2.0  # a quadratic replaces the line where it departs from it by more, px
STEP_PX = 4             # polyline sample spacing, image rows

__all__ = ["label_rows", "binary_label", "MIN_ROWS_FRAC", "CURVE_MIN_DEV_PX", "STEP_PX"]


def binary_label(label: np.ndarray, size: tuple[int, int] | None = None) -> np.ndarray:
    """A grey label image -> (h, w) uint8 {0, 1}, resized (linear) to ``size`` (w, h) when given.

    Row lines are where the label is above half of white (> 127), CRDLD's white-on-black convention.
    A label whose brightest pixel is at most 127 (lines stored as 0/1, or drawn dark, e.g. in red
    read as grey) is first stretched so that its brightest pixel is white: such a file would
    otherwise read as no rows at all.

    >>> import numpy as np
    >>> lab = np.zeros((4, 4), np.uint8); lab[:, 1] = 1          # a 0/1 label
    >>> binary_label(lab)[:, 1].tolist(), int(binary_label(lab).sum())
    ([1, 1, 1, 1], 4)
    """
    lab = np.asarray(label)
    m = int(lab.max()) if lab.size else 0
    if 0 < m <= 127:
        lab = (lab.astype(np.float32) * (255.0 / m)).round().astype(np.uint8)
    if size is not None and lab.shape[::-1] != tuple(size):
        lab = cv2.resize(lab, tuple(size), interpolation=cv2.INTER_LINEAR)
    return (lab > 127).astype(np.uint8)


def _on(label: np.ndarray) -> np.ndarray:
    if not isinstance(label, np.ndarray) or label.ndim != 2 or 0 in label.shape:
        raise MaskError(f"label: expected a non-empty 2-D array, got {getattr(label, 'shape', type(label).__name__)}")
    if label.dtype == np.bool_:
        return label
    if label.dtype == np.uint8:
        return label >= 1 if int(label.max()) <= 1 else label > 127
    raise MaskError(f"label: unsupported dtype {label.dtype} (expected uint8 or bool)")


def _runs(line: np.ndarray) -> list[tuple[int, int]]:
    """[start, end) of the runs of True in a 1-D bool array."""
    d = np.diff(np.concatenate([[0], line.view(np.int8), [0]]))
    return list(zip(np.flatnonzero(d == 1).tolist(), np.flatnonzero(d == -1).tolist(), strict=True))


def _chains(on: np.ndarray) -> list[tuple[np.ndarray, np.ndarray]]:
    """(y, x) centres of every labelled line, traced bottom-up (see the module docstring, step 2)."""
    done: list[tuple[list[float], list[float]]] = []
    active: list[tuple[int, int, list[float], list[float], bool]] = []  # (start, end, ys, xs, from_junction)
    for y in range(on.shape[0] - 1, -1, -1):
        runs = _runs(on[y])
        touch = [[j for j, (a, b, *_) in enumerate(active) if a <= e and s <= b] for s, e in runs]  # 8-connected
        users = [[i for i, t in enumerate(touch) if j in t] for j in range(len(active))]
        nxt = []
        for i, (s, e) in enumerate(runs):
            t = touch[i]
            if len(t) == 1 and len(users[t[0]]) == 1:      # the chain goes on
                _, _, ys, xs, junction = active[t[0]]
                ys.append(float(y))
                xs.append(0.5 * (s + e - 1))
                nxt.append((s, e, ys, xs, junction))
            else:                                          # a new chain (after a junction if touching)
                nxt.append((s, e, [float(y)], [0.5 * (s + e - 1)], bool(t)))
        for j, (_, _, ys, xs, junction) in enumerate(active):
            if not (len(users[j]) == 1 and len(touch[users[j][0]]) == 1) and not junction:
                done.append((ys, xs))
        active = nxt
    done += [(ys, xs) for _, _, ys, xs, junction in active if not junction]
    return [(np.asarray(ys), np.asarray(xs)) for ys, xs in done]


def _tangent_continued(coef: np.ndarray, y: np.ndarray, lo: float, hi: float) -> np.ndarray:
    """polyval(coef, y) inside [lo, hi], continued along the end tangents outside it."""
    yc = np.clip(y, lo, hi)
    return np.polyval(coef, yc) + np.polyval(np.polyder(coef), yc) * (y - yc)


def label_rows(label: np.ndarray) -> list[Row]:
    """Ground-truth rows of a label mask, sorted by x_bottom.

    Parameters
    ----------
    label : (H, W) ndarray
        uint8 (0..255 thresholded at 127, or 0/1) or bool; white row lines on black.

    Returns
    -------
    rows : list of Row
        In the label's pixel frame; ``confidence`` 1, ``support_px`` the centres used.

    Examples
    --------
    >>> import cv2, numpy as np
    >>> lab = np.zeros((100, 100), np.uint8)
    >>> _ = cv2.line(lab, (20, 99), (40, 0), 255, 3)
    >>> (row,) = label_rows(lab)
    >>> round(row.x_bottom, 1), round(row.angle_deg, 1), row.curved
    (19.9, 11.5, False)
    """
    on = _on(label)
    H, W = on.shape
    rows = []
    for ys, xs in _chains(on):
        if ys.size < max(3, MIN_ROWS_FRAC * H) or ys.max() - ys.min() < 2:
            continue
        line = np.polyfit(ys, xs, 1)
        quad = np.polyfit(ys, xs, 2) if ys.size >= 6 else None
        lo, hi = float(ys.min()), float(ys.max())
        y_s = np.arange(H - 1.0, -1e-9, -float(STEP_PX))
        if y_s[-1] != 0.0:
            y_s = np.append(y_s, 0.0)
        curved = quad is not None and float(np.abs(np.polyval(quad, np.linspace(lo, hi, 32))
                                                   - np.polyval(line, np.linspace(lo, hi, 32))).max()) > CURVE_MIN_DEV_PX
        x_s = _tangent_continued(quad if curved else line, y_s, lo, hi)
        inside = (x_s >= -0.5) & (x_s <= W - 0.5)
        mid = int(np.argmin(np.abs(y_s - 0.5 * (lo + hi))))
        if not inside[mid]:
            continue
        a = mid
        while a > 0 and inside[a - 1]:
            a -= 1
        b = mid
        while b < y_s.size - 1 and inside[b + 1]:
            b += 1
        y_s, x_s = y_s[a:b + 1], x_s[a:b + 1]
        slope = float(line[0])                        # dx per px down
        rows.append(Row(points=np.stack([x_s, y_s], axis=1).astype(np.float32),
                        angle_deg=math.degrees(math.atan(-slope)),
                        x_bottom=float(np.polyval(line, H - 1.0)), confidence=1.0, curved=curved,
                        support_px=float(ys.size)))
    rows.sort(key=lambda r: r.x_bottom)
    return rows
