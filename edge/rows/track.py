"""The row stage's fast path: the previous frame's rows followed into this frame, or None.

Consecutive frames of one camera stream see the same rows a few pixels apart. ``follow_rows``
looks for each of the previous frame's rows in a window around where it was, refits it to the
mask there, and accepts the result only when this frame's mask confirms every row on its own:
each row still has mask support and strong support (``min_strong_support``) along its length,
moved less than a share of the row spacing, no two rows cross, and no mask between the outermost
rows lies away from every row (a row the set skips, a different field, heavy weeds). Anything else
returns None and the caller runs the full search (``edge.rows.extract_rows``); a row coming into
view beside the outer ones waits for the caller's next full search (``rows.track_redetect_every``).
The previous rows only say where to look; every row returned is measured on this frame's mask.

Everything here is in working-mask px: x right, y down, origin top-left, pixel centres at integers.
"""

from __future__ import annotations

import math
from collections.abc import Sequence

import numpy as np

from edge.config import RowsConfig
from edge.rows.row import Row


def follow_rows(mask: np.ndarray, previous: Sequence[Row], cfg: RowsConfig, threshold: float,
                strong_threshold: float) -> tuple[list[Row] | None, str]:
    """The rows of ``previous`` (the stream's last frame, the same mask px) found again in ``mask``.

    Parameters
    ----------
    mask : (h, w) float32
        This frame's row probabilities in [0, 1] at the working resolution.
    previous : sequence of Row
        The last frame's rows in the same px, sorted by ``x_bottom``.
    cfg : RowsConfig
        ``track_*`` settings, and ``min_support``, ``min_length_frac``, ``min_strong_support``,
        ``no_cross_top_frac`` as the full search uses them.
    threshold : float
        Probability above which the mask counts as a row (the pipeline's ``rows_threshold``).
    strong_threshold : float
        The model's threshold: rows must reach it along ``min_strong_support`` of their length.

    Returns
    -------
    rows : list of Row or None
        One row per previous row, sorted by ``x_bottom``, ends on the mask's borders or where the
        previous row ended (far end); None when the mask does not confirm them (or is not a float
        probability map: the full search then checks it and names the problem).
    why : str
        ``"followed"``, or the first check that failed: ``input`` (not a probability map, or too many
        rows), ``short`` (too few image rows), ``order`` (the previous rows cross near the robot),
        ``fit``, ``visible``, ``support`` (a row lacks cover or strong support), ``moved``,
        ``crossing`` (two rows meet), ``untracked`` (mask away from every row).

    Examples
    --------
    >>> import cv2, numpy as np
    >>> from edge.rows import extract_rows
    >>> from edge.rows.track import follow_rows
    >>> from edge.config import RowsConfig
    >>> a = np.zeros((256, 340), np.float32)
    >>> for xb, xt in ((40, 140), (170, 170), (300, 200)):
    ...     _ = cv2.line(a, (xb, 255), (xt, 60), 1.0, 5)
    >>> rows = extract_rows(a)
    >>> b = np.roll(a, 3, axis=1)  # the next frame: the rows 3 px to the right
    >>> moved, why = follow_rows(b, rows, RowsConfig(), 0.4, 0.5)
    >>> why, [round(r.x_bottom - p.x_bottom) for r, p in zip(moved, rows)]
    ('followed', [3, 3, 3])
    >>> follow_rows(np.zeros_like(a), rows, RowsConfig(), 0.4, 0.5)
    (None, 'fit')
    """
    if mask.ndim != 2 or mask.dtype != np.float32 or not previous or len(previous) > cfg.track_max_rows:
        return None, "input"
    hw, ww = mask.shape
    if hw < 32 or ww < 32 or not (mask.min() >= 0.0 and mask.max() <= 1.0):  # NaN fails both
        return None, "input"
    step = float(cfg.track_step_px)
    y_top = np.array([float(r.points[:, 1].min()) for r in previous])
    ys = np.arange(hw - 1.0, max(0.0, float(y_top.min())) - 0.5, -step)  # near -> far
    S, R = ys.size, len(previous)
    if S < 4:
        return None, "short"
    xp = _rows_x(previous, ys)  # (R, S) where each row was
    alive = (ys[None, :] >= y_top[:, None] - 0.5 * step) & (xp >= -0.5) & (xp <= ww - 0.5)
    if np.any(np.diff(xp, axis=0)[:, :max(2, int(S * (1.0 - cfg.no_cross_top_frac)))] <= 0.0):
        return None, "order"  # the previous rows are not ordered left to right near the robot
    yi = ys.astype(np.int64)
    u = (ys - (hw - 1) / 2.0) / hw

    # pass 1: the mask's centre in a wide window (at most half-way to a neighbour); pass 2: in a
    # narrow one around the pass-1 fit (weeds and the flank of a neighbour drop out)
    reach = max(2, int(round(cfg.track_search_frac * hw)))
    gap_l, gap_r = _gaps(xp)
    lo, hi = np.maximum(-reach, -0.5 * gap_l), np.minimum(reach, 0.5 * gap_r)
    q = slice(None, None, 2)  # pass 1 on every other sampled image row: a first fit needs no more
    c1, w1 = _centres(mask, yi[q], xp[:, q], lo[:, q], hi[:, q], alive[:, q], threshold, reach)
    curved = np.array([r.curved for r in previous])
    fit = _fit(u[q], c1, w1, curved, rounds=1)
    if fit is None:
        return None, "fit"
    Xf = _eval(fit, u)
    narrow = max(2, int(round(cfg.fit_tol_frac * hw * 0.5)))
    gap_l, gap_r = _gaps(Xf)
    lo2 = np.maximum(np.maximum(-narrow, lo + xp - Xf), -0.5 * gap_l)
    hi2 = np.minimum(np.minimum(narrow, hi + xp - Xf), 0.5 * gap_r)
    shown = ys[None, :] >= y_top[:, None] - 0.5 * step  # not above where each row ended
    inside = (Xf >= -0.5) & (Xf <= ww - 0.5) & shown
    c2, w2 = _centres(mask, yi, Xf, lo2, hi2, inside, threshold, narrow)
    fit = _fit(u, c2, w2, curved)
    if fit is None:
        return None, "fit"
    Xf = _eval(fit, u)
    inside = (Xf >= -0.5) & (Xf <= ww - 0.5) & shown

    # the evidence on this frame: cover (mask within 1-2 px) and strong support along each row
    xr = np.clip(np.rint(Xf).astype(np.int64), 0, ww - 1)
    band = np.arange(-2, 3)
    xb = np.clip(xr[..., None] + band, 0, ww - 1)
    vals = mask[yi[None, :, None], xb]  # (R, S, 5)
    r_cov = max(1, int(round(cfg.cover_tol_frac * hw)))
    cover = (vals[..., 2 - r_cov:3 + r_cov] >= threshold).any(axis=2) & inside
    strong = (vals >= strong_threshold).any(axis=2) & inside
    n_vis = inside.sum(axis=1)
    if np.any(n_vis < 2):
        return None, "visible"
    support = cover.sum(axis=1) / n_vis
    # px of row length per sample (a slanted row is longer than its height)
    ds = step * np.hypot(1.0, np.gradient(Xf, axis=1) / step)
    covered_px = (cover * ds).sum(axis=1)
    was = np.array([r.confidence for r in previous])
    if (np.any(support < np.maximum(cfg.min_support, cfg.track_min_support * was))
            or np.any(covered_px < cfg.min_length_frac * hw)
            or np.any(strong.sum(axis=1) / n_vis < cfg.min_strong_support)):
        return None, "support"
    # moved less than a share of the local row spacing (of the height, for one row) where it is seen
    gap_l, gap_r = _gaps(Xf)
    local = np.minimum(gap_l, gap_r)  # to the nearer neighbour; a lone row: the height
    local[np.isinf(local)] = float(hw)
    moved = np.where(inside, np.abs(Xf - xp) / np.maximum(local, 1.0), 0.0).sum(axis=1) / n_vis
    if np.any(moved > cfg.track_max_shift_frac):
        return None, "moved"
    low = ys >= cfg.no_cross_top_frac * (hw - 1)
    if R > 1 and np.any(np.diff(np.where(inside, Xf, np.nan)[:, low], axis=0) <= 1.0):
        return None, "crossing"  # two rows meet or cross below the vanishing-point zone
    if _untracked_share(mask, yi, Xf, inside, local, threshold, cfg, hw) > cfg.track_max_untracked:
        return None, "untracked"
    return _rows_out(fit, ys, Xf, inside, y_top, support, covered_px, hw, ww), "followed"


def _centres(mask: np.ndarray, yi: np.ndarray, xp: np.ndarray, lo: np.ndarray, hi: np.ndarray,
             alive: np.ndarray, threshold: float, reach: int) -> tuple[np.ndarray, np.ndarray]:
    """(R, S) probability-weighted centre x of the mask above ``threshold`` within [xp + lo, xp + hi]
    at each sampled image row, and its weight (0 where nothing is above it)."""
    ww = mask.shape[1]
    offs = np.arange(-reach, reach + 1, dtype=np.float32)
    x0 = np.rint(xp).astype(np.float32)
    xi = x0[..., None] + offs  # (R, S, O)
    ok = alive[..., None] & (offs >= lo[..., None]) & (offs <= hi[..., None]) & (xi >= 0) & (xi <= ww - 1)
    v = mask[yi[None, :, None], np.clip(xi, 0, ww - 1).astype(np.intp)]
    w = np.maximum(v - np.float32(threshold), np.float32(0.0))
    w *= ok
    tot = w.sum(axis=2)
    c = np.divide(w @ offs, tot, out=np.zeros_like(tot), where=tot > 0) + x0
    return c.astype(np.float64), tot


def _rows_x(rows: Sequence[Row], ys: np.ndarray) -> np.ndarray:
    """(R, S) x of each row's polyline at image rows ``ys`` (``Row.x_at``; two-point rows, straight
    ones, in closed form at once)."""
    out = np.empty((len(rows), ys.size))
    two = [k for k, r in enumerate(rows) if r.points.shape[0] == 2 and r.points[0, 1] != r.points[1, 1]]
    if two:
        p = np.stack([rows[k].points for k in two]).astype(np.float64)  # (T, 2, 2)
        slope = (p[:, 1, 0] - p[:, 0, 0]) / (p[:, 1, 1] - p[:, 0, 1])
        out[two] = p[:, :1, 0] + slope[:, None] * (ys[None, :] - p[:, :1, 1])
    for k, r in enumerate(rows):
        if k not in two:
            out[k] = r.x_at(ys)
    return out


def _fit(u: np.ndarray, c: np.ndarray, w: np.ndarray, curved: np.ndarray, rounds: int = 2) -> np.ndarray | None:
    """(R, 3) [c0, c1, c2] of x = c0 + c1 u + c2 u^2 (c2 = 0 for straight rows): least squares over
    the samples with weight; after each round samples more than 3x the RMS residual (and more than
    2 px) off drop out. None when a row has fewer than 4 samples."""
    on = w > 0
    U = np.stack([np.ones_like(u), u, u * u, u ** 3, u ** 4], axis=1)  # (S, 5) powers of u
    n = on.sum(axis=1)
    for _ in range(rounds):
        if np.any(n < 4):
            return None
        Wt = on.astype(np.float64)
        m = Wt @ U  # (R, 5): sums of u^k over each row's samples
        b = (Wt * c) @ U[:, :3]  # (R, 3): sums of x u^k
        N = m[:, [[0, 1, 2], [1, 2, 3], [2, 3, 4]]]  # the normal matrix, (R, 3, 3)
        N[~curved, 2, :] = 0.0
        N[~curved, :, 2] = 0.0
        N[~curved, 2, 2] = 1.0
        b[~curved, 2] = 0.0
        try:
            coef = np.linalg.solve(N, b[..., None])[..., 0]
        except np.linalg.LinAlgError:
            return None
        res = np.abs(c - _eval(coef, u))
        rms = np.sqrt((res * res * Wt).sum(axis=1) / n)
        on &= res <= np.maximum(2.0, 3.0 * rms)[:, None]
        n = on.sum(axis=1)
    return coef if np.all(n >= 4) else None


def _eval(coef: np.ndarray, u: np.ndarray) -> np.ndarray:
    return coef[:, :1] + coef[:, 1:2] * u[None, :] + coef[:, 2:3] * (u * u)[None, :]


def _gaps(x: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """(R, S) px from each row to its left and to its right neighbour at each sample (inf where none)."""
    d = np.diff(x, axis=0)
    edge = np.full((1, x.shape[1]), np.inf)
    return np.vstack([edge, d]), np.vstack([d, edge])


def _untracked_share(mask: np.ndarray, yi: np.ndarray, Xf: np.ndarray, inside: np.ndarray, local: np.ndarray,
                     threshold: float, cfg: RowsConfig, hw: int) -> float:
    """Share of the sampled image rows (every 4th) where the mask is above ``threshold`` in at least two
    px between the outermost rows and farther than ``track_band_frac`` of the local spacing (at most
    ``refine_tol_frac`` of the height) from every row: a row the set skips, another field, weeds."""
    sel = slice(None, None, 4)
    m = mask[yi[sel]] >= threshold  # (S', w)
    x = Xf[:, sel]
    half = np.minimum(cfg.track_band_frac * local[:, sel], cfg.refine_tol_frac * hw)
    # every row's band [x - half, x + half] on each sampled image row, as +1 / -1 marks summed up
    S2, W = m.shape
    lo = np.clip(np.ceil(x - half), 0, W).astype(np.intp)
    hi = np.clip(np.floor(x + half) + 1, 0, W).astype(np.intp)
    ok = inside[:, sel] & (hi > lo)
    marks = np.zeros((S2, W + 1), np.int32)
    rows_i = np.broadcast_to(np.arange(S2), x.shape)
    np.add.at(marks, (rows_i[ok], lo[ok]), 1)
    np.add.at(marks, (rows_i[ok], hi[ok]), -1)
    near = np.cumsum(marks[:, :W], axis=1) > 0
    # only between the outermost rows: rows coming into view beside them wait for the next full search
    xin = np.where(inside[:, sel], x, np.nan)
    has = inside[:, sel].any(axis=0)
    left = np.where(has, np.nanmin(np.where(has, xin, 0.0), axis=0), np.inf)
    right = np.where(has, np.nanmax(np.where(has, xin, 0.0), axis=0), -np.inf)
    cols = np.arange(W)
    between = (cols[None, :] > left[:, None]) & (cols[None, :] < right[:, None])
    away = np.count_nonzero(m & ~near & between, axis=1)
    return float(np.count_nonzero(away >= 2)) / max(1, m.shape[0])


def _rows_out(fit: np.ndarray, ys: np.ndarray, Xf: np.ndarray, inside: np.ndarray, y_top: np.ndarray,
              support: np.ndarray, covered: np.ndarray, hw: int, ww: int) -> list[Row]:
    """The rows of the fit, each from its near border up to its ``y_top`` or a side border (near ->
    far), the angle from the straight chord of its visible part; straight rows in closed form."""
    y0 = (hw - 1) / 2.0
    c0, c1, c2 = fit[:, 0], fit[:, 1], fit[:, 2]
    ub = (hw - 1.0 - y0) / hw
    x_bottom = c0 + c1 * ub + c2 * ub * ub
    beta = c1 / hw  # straight rows: x = alpha + beta y
    alpha = c0 - beta * y0
    with np.errstate(divide="ignore", invalid="ignore"):
        ya, yb = -alpha / beta, (ww - 1.0 - alpha) / beta
    flat = np.abs(beta) <= 1e-12
    y_hi = np.where(flat, hw - 1.0, np.minimum(hw - 1.0, np.maximum(ya, yb)))
    y_lo = np.where(flat, np.maximum(0.0, y_top), np.maximum(np.maximum(0.0, y_top), np.minimum(ya, yb)))
    y_far = np.minimum(y_lo, y_hi - 1.0)
    x_near = np.clip(alpha + beta * y_hi, 0.0, ww - 1.0)
    x_far = np.clip(alpha + beta * y_far, 0.0, ww - 1.0)
    angle = np.degrees(np.arctan((x_far - x_near) / (y_hi - y_far)))  # dx per px of height going up
    rows = []
    for k in range(fit.shape[0]):
        if c2[k] != 0.0:  # curved: the fit's samples inside the image
            y_in, x_in = ys[inside[k]], np.clip(Xf[k, inside[k]], 0.0, ww - 1.0)
            pts = np.stack([x_in, y_in], axis=1).astype(np.float32)
            dy = float(y_in[0] - y_in[-1])
            a = math.degrees(math.atan(float(x_in[-1] - x_in[0]) / dy)) if dy > 0 else 0.0
        else:
            pts = np.array([[x_near[k], y_hi[k]], [x_far[k], y_far[k]]], np.float32)
            a = float(angle[k])
        rows.append(Row(points=pts, angle_deg=a, x_bottom=float(x_bottom[k]), confidence=min(1.0, float(support[k])),
                        curved=bool(c2[k] != 0.0), support_px=float(covered[k])))
    return rows
