"""Step 8: the vanishing point and the fan of lines through it."""

from __future__ import annotations

import math

import numpy as np

from edge.config import RowsConfig
from edge.rows.fit import _samples
from edge.rows.geometry import Centres, WorkGrid
from edge.rows.row import Row


def half_max_span(profile: np.ndarray, k: int) -> tuple[int, int]:
    """(lo, hi) indices of the run around peak ``k`` where ``profile`` stays >= half its value."""
    half = 0.5 * profile[k]
    below = np.flatnonzero(profile[:k] < half)  # vectorised walk: the nearest drops below half on each side
    lo = int(below[-1]) + 1 if below.size else 0
    below = np.flatnonzero(profile[k + 1:] < half)
    hi = k + int(below[0]) if below.size else profile.size - 1
    return lo, hi

def _line_ab(r: Row) -> tuple[float, float]:
    """(a, b) of a straight row's line x = a + b y through its end points, px."""
    p = r.points.astype(np.float64)
    dy = p[-1, 1] - p[0, 1]
    b = (p[-1, 0] - p[0, 0]) / dy if abs(dy) > 1e-9 else 0.0
    return float(p[0, 0] - b * p[0, 1]), float(b)


def _to_mask_px(r: Row, sx: float, sy: float, W: int, H: int) -> Row:
    """A working-px row in mask px, its points clipped to the mask (as ``_make_rows`` does)."""
    m = r.scaled(1.0 / sx, 1.0 / sy)
    pts = np.stack([np.clip(m.points[:, 0], 0.0, W - 1.0), np.clip(m.points[:, 1], 0.0, H - 1.0)], axis=1)
    return Row(points=pts.astype(np.float32), angle_deg=m.angle_deg, x_bottom=m.x_bottom,
               confidence=m.confidence, curved=False, support_px=m.support_px)


def _vanishing_point(rows: list[Row], cfg: RowsConfig, h: int) -> tuple[float, float] | None:
    """Common vanishing point (x, y) of straight rows, px of their frame (h px high), or None.

    Least squares on the perpendicular distances to the rows' lines, weighted by each row's support
    and re-weighted (Cauchy-like, scale ``vp_tol_frac`` x h) so that a stray row does not drag it.
    None when fewer than 3 rows pass within ``vp_tol_frac`` x h of it, when they hold less than
    ``vp_min_inlier_share`` of the support, when the lines are (nearly) parallel, or when the point
    lies outside [``vp_min_y_frac``, ``vp_max_y_frac``] x h (rows converging ahead, not a top view).
    """
    ab = np.array([_line_ab(r) for r in rows])
    w = np.array([max(r.support_px, 1e-6) for r in rows])
    n = np.hypot(1.0, ab[:, 1])
    A = np.stack([1.0 / n, -ab[:, 1] / n], axis=1)  # (x_v - b y_v - a) / n = distance
    rhs = ab[:, 0] / n
    tol = cfg.vp_tol_frac * h
    wk = w.copy()
    for _ in range(6):
        sw = np.sqrt(wk)[:, None]
        sol, _, rank, sv = np.linalg.lstsq(A * sw, rhs * sw[:, 0], rcond=None)
        if rank < 2 or sv[1] < 1e-4 * sv[0]:
            return None
        res = np.abs(A @ sol - rhs)
        wk = w / np.maximum(1.0, res / tol) ** 2
    inl = res <= tol
    if inl.sum() < 3 or w[inl].sum() < cfg.vp_min_inlier_share * w.sum():
        return None
    xv, yv = float(sol[0]), float(sol[1])
    if not cfg.vp_min_y_frac * h <= yv <= cfg.vp_max_y_frac * h:
        return None
    return xv, yv


def _fan_rows(strength: np.ndarray, near_mask: np.ndarray, vp: tuple[float, float], cfg: RowsConfig,
              threshold: float, grid: WorkGrid, pts: Centres, fitted: list[Row]) -> list[Row]:
    """Rows among the lines through the vanishing point, working px.

    Every line through ``vp`` that reaches the image between ``fan_top_frac`` x hw and the bottom is
    scored by the mean mask strength along it (bilinear, ``fan_step_px`` steps; the line must be visible for
    ``min_length_frac`` of the height); the local maxima of at least ``fan_min_score`` x threshold,
    strongest first and ``fan_min_sep_frac`` of the width apart at 3/4 of the height, are the rows
    (sub-pixel by a parabola through the peak).  A row runs from its near border to its far border,
    or to just below the vanishing point; its confidence is its support share (as in ``_make_rows``).
    Each fan row is then refitted to the centre points (px, py) in a ``fit_tol_frac`` band around it
    (three rounds, the band following the fit) when that moves it by less than twice the band.  Fitted rows the fan cannot see (less than the minimum length
    below ``fan_top_frac``: outer rows that leave the image high up) are kept when they pass the
    vanishing point within ``vp_tol_frac`` and duplicate no fan row.
    """
    hw, ww, px, py = grid.hw, grid.ww, pts.px, pts.py
    xv, yv = vp
    y_top = max(cfg.fan_top_frac * hw, yv + 0.1 * hw)
    step = float(cfg.fan_step_px)
    ys = np.arange(math.ceil(y_top), hw, step)
    if ys.size < 4:
        return []
    depth = (hw - 1.0) - yv
    t = (hw - 1.0 - ys) / depth                       # 0 at the bottom, 1 at the vanishing point
    t0 = float(t[0])
    lo = min(0.0, (0.0 - xv * t0) / (1.0 - t0))       # bottom x of the lines through the corners at y_top
    hi = max(ww - 1.0, (ww - 1.0 - xv * t0) / (1.0 - t0))
    xb = np.arange(math.floor(lo), math.ceil(hi) + 1.0, 1.0)
    # (n_lines, n_ys) sample grid in float32; gathers from the flattened map (bilinear along x)
    xg = xb.astype(np.float32)[:, None] * (1.0 - t).astype(np.float32)[None, :] + np.float32(xv) * t.astype(np.float32)[None, :]
    inside = (xg >= 0.0) & (xg <= ww - 1.0)
    nvis = np.count_nonzero(inside, axis=1)
    long_enough = nvis * step >= cfg.min_length_frac * hw
    score = np.zeros(xb.size)
    # early exit: a line visible for too short a stretch scores 0, so only the others are sampled
    use = np.flatnonzero(long_enough)
    if use.size:
        xg, inside = xg[use], inside[use]
        np.clip(xg, 0.0, ww - 1.001, out=xg)
        x0 = xg.astype(np.intp)
        fx = xg - x0
        flat = x0
        flat += (ys.astype(np.intp) * ww)[None, :]
        sflat = strength.ravel()
        val = sflat.take(flat)
        if ww > 1:  # bilinear along x: left + (right - left) fx, the differences taken once per pixel
            dflat = np.empty_like(sflat)
            np.subtract(sflat[1:], sflat[:-1], out=dflat[:-1])
            dflat[-1] = 0.0
            step = dflat.take(flat)
            step *= fx
            val += step
        val *= inside
        score[use] = val.sum(axis=1) / np.maximum(nvis[use], 1)
    score = np.convolve(score, [0.25, 0.5, 0.25], mode="same")
    y_ref = 0.75 * (hw - 1.0)
    t_ref = (hw - 1.0 - y_ref) / depth
    sep = cfg.fan_min_sep_frac * ww
    floor_score = cfg.fan_min_score * threshold
    peak = np.zeros(score.size, bool)
    peak[1:-1] = (score[1:-1] >= score[:-2]) & (score[1:-1] >= score[2:]) & (score[1:-1] >= floor_score)
    # strongest first; a row is the score-weighted centre of its peak above half the peak's height
    # (a thick strip scores a plateau: one row at its centre), and its whole peak is used up
    taken = np.zeros(score.size, bool)
    lines: list[tuple[float, float]] = []
    kept_ref: list[float] = []
    for k in np.flatnonzero(peak)[np.argsort(-score[peak], kind="stable")]:
        if taken[k]:
            continue
        half = 0.5 * score[k]
        lo_k, hi_k = half_max_span(score, k)
        taken[lo_k:hi_k + 1] = True
        wk = score[lo_k:hi_k + 1] - half + 1e-9
        x_b = float((xb[lo_k:hi_k + 1] * wk).sum() / wk.sum())
        xr = x_b * (1.0 - t_ref) + xv * t_ref
        if all(abs(xr - j) >= sep for j in kept_ref):
            kept_ref.append(xr)
            lines.append((x_b, (xv - x_b) / depth))    # x at the bottom, dx per px up
    y_end = max(0.0, yv + 0.05 * hw)
    if lines and px.size:
        lines = _refit_to_centres(lines, px, py, cfg, hw)
    # fitted rows above the fan's band: kept as they are when they meet the vanishing point
    for r in fitted:
        a, b = _line_ab(r)
        if abs(xv - a - b * yv) / math.hypot(1.0, b) > cfg.vp_tol_frac * hw:
            continue
        y_lo = float(r.points[:, 1].min())
        if float(r.points[:, 1].max()) - max(y_lo, y_top) >= cfg.min_length_frac * hw:
            continue  # the fan saw its stretch: a row there is a fan row or no row
        ym = 0.5 * (y_lo + float(r.points[:, 1].max()))
        if any(abs((lb + sl * (hw - 1.0 - ym)) - (a + b * ym)) < sep for lb, sl in lines):
            continue
        lines.append((a + b * (hw - 1.0), -b))
    rows = [_line_row(x_b, slope, y_end, near_mask, cfg, hw, ww) for x_b, slope in lines]
    return [r for r in rows if r is not None]


def _refit_to_centres(lines: list[tuple[float, float]], px: np.ndarray, py: np.ndarray, cfg: RowsConfig,
                      hw: int) -> list[tuple[float, float]]:
    """Each fan line (x at the bottom, dx per px up) refitted to the centre points in a
    ``fit_tol_frac`` band around it, three rounds with the band following the fit, so that rows that
    do not meet exactly at one point (a lens, a slope) keep their own line; a refit that moves a line
    by more than twice the band, or lacks points, keeps the fan line."""
    xl = np.array([lb + sl * (hw - 1.0 - py[None, :]) for lb, sl in lines]).reshape(len(lines), -1)
    owner = np.argmin(np.abs(px[None, :] - xl), axis=0)
    band = max(1.5, cfg.fit_tol_frac * hw)
    up = hw - 1.0 - py
    out = list(lines)
    for k, (a0, b0) in enumerate(lines):
        a1, b1 = a0, b0
        mine = np.flatnonzero(owner == k)
        pk, uk, yk = px[mine], up[mine], py[mine]
        for _ in range(3):
            sel = np.abs(pk - (a1 + b1 * uk)) <= band
            n = int(np.count_nonzero(sel))
            if n < 8:
                break
            ys_k = yk[sel]
            if float(ys_k.max() - ys_k.min()) < cfg.min_length_frac * hw:
                break
            b1, a1 = _line_fit(uk[sel], pk[sel])
        else:
            if abs(a1 - a0) <= 2 * band and abs(b1 - b0) * hw <= 2 * band:
                out[k] = (a1, b1)
    return out


def _line_fit(u: np.ndarray, x: np.ndarray) -> tuple[float, float]:
    """(slope, intercept) of the least-squares line x = intercept + slope u (as ``np.polyfit(u, x, 1)``,
    closed form on centred data: one pass instead of an SVD)."""
    um, xm = float(u.mean()), float(x.mean())
    du = u - um
    b = float(du @ (x - xm)) / float(du @ du)
    return b, xm - b * um


def _line_row(x_b: float, slope: float, y_end: float, near_mask: np.ndarray, cfg: RowsConfig,
              hw: int, ww: int) -> Row | None:
    """The Row of the line x(y) = x_b + slope (hw - 1 - y), working px, from its near border up to
    y_end or its far border; None when it is not visible or lacks the support a fitted row needs
    (``_make_rows``)."""
    y_lo, y_hi = y_end, hw - 1.0
    if abs(slope) > 1e-12:
        ya, yb = hw - 1.0 - (0.0 - x_b) / slope, hw - 1.0 - (ww - 1.0 - x_b) / slope
        y_lo, y_hi = max(y_lo, min(ya, yb)), min(y_hi, max(ya, yb))
    elif not 0.0 <= x_b <= ww - 1.0:
        return None
    if y_hi - y_lo < 1.0:
        return None
    span_y = np.array([y_hi, y_lo])
    span_x = x_b + slope * (hw - 1.0 - span_y)
    si, sj, visible = _samples(span_y, span_x, hw, ww)
    covered = float(np.count_nonzero(near_mask[si, sj])) if si.size else 0.0
    if covered < cfg.min_length_frac * hw or covered < cfg.min_support * visible:
        return None
    return Row(points=np.stack([span_x, span_y], axis=1).astype(np.float32),
               angle_deg=float(math.degrees(math.atan(slope))), x_bottom=x_b,
               confidence=float(min(1.0, covered / max(visible, 1.0))), curved=False, support_px=covered)
