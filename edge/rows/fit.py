"""Steps 5-7: rows seeded from the clusters, least-squares refits (lines, optionally quadratics), support and extension to the border."""

from __future__ import annotations

import math
from dataclasses import dataclass, replace

import cv2
import numpy as np

from edge.config import RowsConfig
from edge.rows.geometry import Centres, CurveRule, WorkGrid
from edge.rows.row import Row

# Row models, vectorised over rows.
#
# A model is x = c0 + c1 u + c2 u^2 in working pixels, u = (y - y0) / hw with y0 = (hw - 1) / 2, used
# as is inside its support range [lo, hi] (in u) and continued along its tangent outside it (no wild
# extrapolation of a quadratic).  Straight rows have c2 = 0.


@dataclass
class _Models:
    c: np.ndarray      # (K, 3) quadratic coefficients [c0, c1, c2] (c2 = 0: straight)
    line: np.ndarray   # (K, 2) least-squares straight fit [c0, c1] (angle, projection)
    lo: np.ndarray     # (K,) support range, u
    hi: np.ndarray     # (K,)
    n: np.ndarray      # (K,) pixels the fit used

    def __len__(self) -> int:
        return int(self.c.shape[0])

    def take(self, idx: np.ndarray) -> _Models:
        return _Models(self.c[idx], self.line[idx], self.lo[idx], self.hi[idx], self.n[idx])

    def x(self, u: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """(K, N) x and dx/du at heights u (N,); dx/du is (K, 1) (it broadcasts) when every model
        is straight (the same values: a straight model's slope is c1 everywhere)."""
        uc = np.minimum(np.maximum(u[None, :], self.lo[:, None]), self.hi[:, None])
        c0, c1, c2 = self.c[:, 0:1], self.c[:, 1:2], self.c[:, 2:3]
        if not self.c[:, 2].any():  # all straight: the c2 terms are zeros, skipped
            x = c0 + c1 * uc
            x += c1 * (u[None, :] - uc)
            return x, c1
        slope = c1 + 2.0 * c2 * uc
        return c0 + c1 * uc + c2 * uc * uc + slope * (u[None, :] - uc), slope


def _assign(px: np.ndarray, pu: np.ndarray, m: _Models, tol: float, hw: int,
            ps: np.ndarray | None = None, dir_tol_deg: float = 90.0, absorb: float | None = None,
            quad: bool = False, ps_angle: np.ndarray | None = None) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Nearest model of each point within tol px (perpendicular, approx.), -1 if none; whether a
    second model is also within tol (ambiguous points, e.g. near the vanishing point); the distance.
    With point directions ``ps`` (dx/dy, NaN = unknown), a point whose direction differs from the
    model's by more than ``dir_tol_deg`` is not near it (it belongs to a row the model crosses), nor is
    a point of unknown direction (an isolated speck under 2 image rows tall)."""
    n = px.shape[0]
    if len(m) == 0:
        return np.full(n, -1), np.zeros(n, bool), np.full(n, np.inf)
    x, slope = m.x(pu)
    d = np.abs(px[None, :] - x) / np.sqrt(1.0 + (slope / hw) ** 2)
    if ps is not None and dir_tol_deg < 90.0:
        # ps_angle: arctan(ps) when the caller has it (the same every refit round)
        dang = np.abs((np.arctan(ps) if ps_angle is None else ps_angle)[None, :] - np.arctan(slope / hw))
        d = np.where(dang <= math.radians(dir_tol_deg), d, np.inf)  # no direction (specks): no row
    best = np.argmin(d, axis=0)
    cols = np.arange(n)
    bd = d[best, cols]
    owner = np.where(bd <= tol, best, -1)
    if len(m) > 1:
        within = d <= tol
        d[best, cols] = np.inf
        amb = (owner >= 0) & (d.min(axis=0) <= tol)
        if absorb is not None:
            owner = _absorb(owner, within, px, pu, len(m), absorb, quad)
    else:
        amb = np.zeros(n, bool)
    return owner, amb, bd


def _moments(px: np.ndarray, pu: np.ndarray, owner: np.ndarray, k: int) -> np.ndarray:
    """(k, 9) least-squares sums of each point group: n, Su, Su2, Su3, Su4, Sx, Sxu, Sxu2, Sxx."""
    sel = owner >= 0
    o, x, u = owner[sel], px[sel], pu[sel]
    u2 = u * u
    return np.stack([np.bincount(o, weights=w, minlength=k) for w in
                     (None, u, u2, u2 * u, u2 * u2, x, x * u, x * u2, x * x)], axis=1)


def _sse(M: np.ndarray, quad: bool) -> np.ndarray:
    """Residual sum of squares of the best line (or quadratic, when quad and better) per row of M."""
    n, Su, Su2, Su3, Su4, Sx, Sxu, Sxu2, Sxx = M.T
    det = n * Su2 - Su * Su
    ok = det > 1e-12
    c1 = np.where(ok, (n * Sxu - Su * Sx) / np.where(ok, det, 1.0), 0.0)
    c0 = (Sx - c1 * Su) / np.maximum(n, 1e-12)
    sse = np.maximum(Sxx - c0 * Sx - c1 * Sxu, 0.0)
    if quad:
        A = np.stack([np.stack([n, Su, Su2], 1), np.stack([Su, Su2, Su3], 1), np.stack([Su2, Su3, Su4], 1)], 1)
        rhs = np.stack([Sx, Sxu, Sxu2], axis=1)
        good = np.abs(np.linalg.det(A)) > 1e-12 * np.maximum(n, 1) ** 3
        if good.any():
            q = np.linalg.solve(A[good], rhs[good][:, :, None])[:, :, 0]
            sse[good] = np.minimum(sse[good], np.maximum(Sxx[good] - np.sum(q * rhs[good], axis=1), 0.0))
    return sse


def _absorb(owner: np.ndarray, within: np.ndarray, px: np.ndarray, pu: np.ndarray, k: int, share: float,
            quad: bool) -> np.ndarray:
    """Join rows that are one row: when ``share`` of row j's points lie within the band of a row i with
    more points AND one line (or quadratic) fits both point sets about as well as each alone (two seeds
    on one curved or ragged row, not two neighbouring rows), j's points go to i."""
    sel = owner >= 0
    onehot = np.zeros((k, owner.size), np.float32)
    onehot[owner[sel], np.flatnonzero(sel)] = 1.0
    cnt = onehot.sum(axis=1)
    frac = (within.astype(np.float32) @ onehot.T) / np.maximum(cnt, 1.0)[None, :]  # [i, j]
    np.fill_diagonal(frac, 0.0)
    pi, pj = np.nonzero((frac >= share) & (cnt[:, None] >= cnt[None, :]) & (cnt[None, :] > 0))
    if pi.size == 0:
        return owner
    M = _moments(px, pu, owner, k)
    rms = np.sqrt(_sse(M, quad) / np.maximum(cnt, 1.0))
    rms_joint = np.sqrt(_sse(M[pi] + M[pj], quad) / np.maximum(cnt[pi] + cnt[pj], 1.0))
    good = rms_joint <= 1.5 * np.maximum(np.maximum(rms[pi], rms[pj]), 1.0)
    target = np.arange(k)
    for j in np.argsort(cnt, kind="stable"):
        cand = pi[good & (pj == j)]
        cand = cand[target[cand] == cand]
        if cand.size:
            target[j] = cand[np.argmax(cnt[cand])]
    if np.array_equal(target, np.arange(k)):
        return owner
    return np.where(sel, target[np.maximum(owner, 0)], -1)


def _fit_models(px: np.ndarray, pu: np.ndarray, owner: np.ndarray, k: int, hw: int, rule: CurveRule) -> _Models:
    """Least-squares x(u) line and quadratic for each of k point groups (owner labels) at once.

    With ``rule.allow``, the quadratic replaces the line when its horizontal residual is below
    ``rule.gain`` times the line's and it departs from the line by more than ``rule.min_dev_px``, but
    not more than ``rule.max_dev_px`` (field rows bend gently; a strong bend is a fit to clutter)."""
    allow_curves, curve_dev, curve_gain, min_pts = rule.allow, rule.min_dev_px, rule.gain, rule.min_pts
    curve_max_dev, curve_snr = rule.max_dev_px, rule.snr
    sel = owner >= 0
    o, x, u = owner[sel], px[sel], pu[sel]

    def s(w: np.ndarray | None) -> np.ndarray:
        return np.bincount(o, weights=w, minlength=k)

    n = s(None)
    u2 = u * u
    Su, Su2, Su3, Su4 = s(u), s(u2), s(u2 * u), s(u2 * u2)
    Sx, Sxu, Sxu2, Sxx = s(x), s(x * u), s(x * u2), s(x * x)
    ok = n >= max(3, min_pts)
    var_u = np.where(n > 0, Su2 / np.maximum(n, 1) - (Su / np.maximum(n, 1)) ** 2, 0.0)
    ok &= var_u * hw * hw >= 4.0  # spans at least a few image rows (not horizontal)
    idx = np.flatnonzero(ok)
    if idx.size == 0:
        z = np.zeros(0)
        return _Models(np.zeros((0, 3)), np.zeros((0, 2)), z, z, z)
    n, Su, Su2, Su3, Su4 = n[idx], Su[idx], Su2[idx], Su3[idx], Su4[idx]
    Sx, Sxu, Sxu2, Sxx = Sx[idx], Sxu[idx], Sxu2[idx], Sxx[idx]
    # straight: [[n, Su], [Su, Su2]] [c0, c1] = [Sx, Sxu]
    det = n * Su2 - Su * Su
    c1 = (n * Sxu - Su * Sx) / det
    c0 = (Sx - c1 * Su) / n
    sse_l = np.maximum(Sxx - c0 * Sx - c1 * Sxu, 0.0)
    line = np.stack([c0, c1], axis=1)
    coef = np.stack([c0, c1, np.zeros_like(c0)], axis=1)
    lo_all = np.full(k, np.inf)
    hi_all = np.full(k, -np.inf)
    np.minimum.at(lo_all, o, u)  # support range in u
    np.maximum.at(hi_all, o, u)
    # a quadratic holds a quarter of its support span beyond each end, then continues along its tangent
    # (this lets refinement reach a curved row's ends without wild extrapolation)
    s_lo, s_hi = lo_all[idx], hi_all[idx]
    ext = 0.25 * (s_hi - s_lo)
    lo, hi = s_lo - ext, s_hi + ext
    if allow_curves:
        A = np.empty((idx.size, 3, 3))
        A[:, 0, 0], A[:, 0, 1], A[:, 0, 2] = n, Su, Su2
        A[:, 1, 0], A[:, 1, 1], A[:, 1, 2] = Su, Su2, Su3
        A[:, 2, 0], A[:, 2, 1], A[:, 2, 2] = Su2, Su3, Su4
        rhs = np.stack([Sx, Sxu, Sxu2], axis=1)
        span_px = (s_hi - s_lo) * hw
        good = (np.abs(np.linalg.det(A)) > 1e-12 * np.maximum(n, 1) ** 3) & (n >= 12) & (span_px >= 8 * curve_dev)
        if good.any():
            q = np.linalg.solve(A[good], rhs[good][:, :, None])[:, :, 0]  # (G, 3) [c0, c1, c2]
            sse_q = np.maximum(Sxx[good] - np.sum(q * rhs[good], axis=1), 0.0)
            grid = np.linspace(0.0, 1.0, 9)[None, :] * (s_hi[good] - s_lo[good])[:, None] + s_lo[good][:, None]
            dev = np.abs(q[:, 0:1] + q[:, 1:2] * grid + q[:, 2:3] * grid * grid
                         - (line[good, 0:1] + line[good, 1:2] * grid)).max(axis=1)
            # the bend must also stand out of the scatter around the curve (ragged blobs fit curves too)
            rms_q = np.sqrt(sse_q / n[good])
            better = ((sse_q < (curve_gain ** 2) * sse_l[good]) & (dev > curve_dev) & (dev <= curve_max_dev)
                      & (dev > curve_snr * rms_q))
            gi = np.flatnonzero(good)[better]
            coef[gi] = q[better]
    return _Models(coef, line, lo, hi, n)


def _merge_duplicates(m: _Models, counts: np.ndarray, tol: float) -> _Models:
    """Drop a model running within tol (mean |dx|, where both are supported) of one with more pixels."""
    k = len(m)
    if k < 2:
        return m
    grid = np.linspace(-0.5, 0.5, 33)
    x, _ = m.x(grid)
    inside = (grid[None, :] >= m.lo[:, None] - 0.05) & (grid[None, :] <= m.hi[:, None] + 0.05)
    both = inside[:, None, :] & inside[None, :, :]
    nb = both.sum(axis=2)
    diff = np.abs(x[:, None, :] - x[None, :, :])
    mean_both = np.where(nb > 0, (diff * both).sum(axis=2) / np.maximum(nb, 1), np.inf)
    close = (mean_both < tol) & (nb >= 3)
    keep = np.zeros(k, bool)
    for i in np.argsort(-counts, kind="stable"):
        if not (close[i] & keep).any():
            keep[i] = True
    return m.take(np.flatnonzero(keep))


def _refine(pts: Centres, init: _Models, tol: float, cfg: RowsConfig, grid: WorkGrid) -> _Models:
    """assign -> least-squares refit rounds of straight rows with a band that narrows from
    ``refine_tol_frac`` of the height to ``fit_tol_frac`` (a seed line a few degrees off still gathers
    its whole row; the last rounds fit only the row's own centre points), then, with ``allow_curves``,
    the same narrowing rounds again where each row may become a quadratic (decided on the whole row,
    gathered by the straight fit).  Points near two rows and on the border are not fitted."""
    px, pu, ps, hw, ww = pts.px, pts.pu, pts.slope, grid.hw, grid.ww
    m = init
    min_pts = max(4, int(0.0625 * hw))  # centre points a row needs to be fitted (not tied to the filters)
    rule = CurveRule(allow=True, min_dev_px=max(1.0, cfg.curve_min_dev_frac * hw), gain=cfg.curve_gain,
                     min_pts=min_pts, max_dev_px=cfg.curve_max_dev_frac * hw, snr=cfg.curve_snr)
    # centre points along the border, where a thick row leaves the image obliquely, are biased
    py = pu * hw + (hw - 1) / 2.0
    edge = (px < 2) | (px > ww - 3) | (py < 2) | (py > hw - 3)
    n_it = cfg.refine_iterations
    wide, narrow = max(cfg.refine_tol_frac, cfg.fit_tol_frac) * hw, max(1.0, cfg.fit_tol_frac * hw)
    absorb = cfg.absorb_share if cfg.absorb_share < 1.0 else None
    stages = [(False, n_it)] + ([(True, max(2, n_it - 1))] if cfg.allow_curves else [])
    last_use, last_k = np.full(px.shape[0], -1), 0
    ps_angle = None if ps is None else np.arctan(ps)  # once, not every round
    for curves, n_st in stages:
        if curves:
            # bend any row? (quadratic fits to the straight rows' points); if none would, stay straight
            probe = _fit_models(px, pu, last_use, last_k, hw, rule)
            if not np.any(probe.c[:, 2] != 0.0):
                break
        for it in range(n_st):
            band = wide if n_st == 1 else wide * (narrow / wide) ** (it / (n_st - 1))
            if it > 0 or curves:
                # before the fit, so the survivor (more points x longer support) gathers all its points
                m = _merge_duplicates(m, m.n * (m.hi - m.lo), tol)
            owner, amb, _ = _assign(px, pu, m, band, hw, ps, cfg.dir_tol_deg,
                                    absorb=absorb if it == 0 else None, quad=curves, ps_angle=ps_angle)
            k = len(m)
            inner = np.where(edge, -1, owner)
            clean = np.where(amb, -1, inner)
            clean_counts = np.bincount(clean[clean >= 0], minlength=k)
            # fit on unambiguous points where a row has enough of them, else on all its points off the
            # border (a row made of border points only is dropped)
            use = np.where((owner >= 0) & (clean_counts[np.maximum(owner, 0)] >= min_pts), clean, inner)
            prev, last_use, last_k = m, use, k
            m = _fit_models(px, pu, use, k, hw, replace(rule, allow=curves))
            if len(m) == 0:
                return m
            if len(m) == len(prev) and np.all(np.abs(m.c - prev.c) @ np.array([1.0, 0.5, 0.25]) < 0.05):
                break  # converged: the narrower bands would change nothing
    return m


def _visible_span(m: _Models, k: int, hw: int, ww: int) -> tuple[np.ndarray, np.ndarray] | None:
    """Model k from its near end (image bottom or side border) to its far end (top or side border):
    (ys, xs) in working px, y decreasing; None when it does not cross the image."""
    y0 = (hw - 1) / 2.0
    if m.c[k, 2] == 0.0:  # straight: x = alpha + beta y
        beta = m.c[k, 1] / hw
        alpha = m.c[k, 0] - beta * y0
        if abs(beta) < 1e-12:
            if not 0.0 <= alpha <= ww - 1:
                return None
            ya, yb = 0.0, hw - 1.0
        else:
            y1, y2 = (0.0 - alpha) / beta, (ww - 1.0 - alpha) / beta
            ya, yb = max(0.0, min(y1, y2)), min(hw - 1.0, max(y1, y2))
            if yb - ya < 1.0:
                return None
        ys = np.array([yb, ya])
        return ys, alpha + beta * ys
    ys = np.linspace(hw - 1.0, 0.0, 65)
    xs = m.take(np.array([k])).x((ys - y0) / hw)[0][0]
    inside = (xs >= 0.0) & (xs <= ww - 1.0)
    if inside.sum() < 2:
        return None
    uc = 0.5 * (m.lo[k] + m.hi[k]) * hw + y0
    ic = int(np.argmin(np.abs(ys - uc)))
    if not inside[ic]:
        cand = np.flatnonzero(inside)
        ic = int(cand[np.argmin(np.abs(cand - ic))])
    a = ic
    while a > 0 and inside[a - 1]:
        a -= 1
    b = ic
    while b < ys.size - 1 and inside[b + 1]:
        b += 1
    out_y, out_x = list(ys[a:b + 1]), list(xs[a:b + 1])

    def cross(i_in: int, i_out: int) -> tuple[float, float]:
        xb = 0.0 if xs[i_out] < 0 else ww - 1.0
        t = (xb - xs[i_in]) / (xs[i_out] - xs[i_in])
        return float(ys[i_in] + t * (ys[i_out] - ys[i_in])), xb

    if a > 0:
        yy, xx = cross(a, a - 1)
        out_y.insert(0, yy)
        out_x.insert(0, xx)
    if b < ys.size - 1:
        yy, xx = cross(b, b + 1)
        out_y.append(yy)
        out_x.append(xx)
    return np.array(out_y), np.array(out_x)


def _samples(ys: np.ndarray, xs: np.ndarray, hw: int, ww: int) -> tuple[np.ndarray, np.ndarray, float]:
    """Working pixels (yi, xi) at 1 px steps along a polyline, and its length, px."""
    if xs.size == 2:  # a straight span: the interpolation in closed form (the same arithmetic as np.interp)
        dx, dy = float(xs[1] - xs[0]), float(ys[1] - ys[0])
        visible = float(np.hypot(dx, dy))
        if visible < 1.0:
            return np.zeros(0, np.int64), np.zeros(0, np.int64), visible
        t = np.arange(0.5, visible, 1.0)
        xi = np.minimum(np.maximum(np.rint((dx / visible) * t + float(xs[0])).astype(np.int64), 0), ww - 1)
        yi = np.minimum(np.maximum(np.rint((dy / visible) * t + float(ys[0])).astype(np.int64), 0), hw - 1)
        return yi, xi, visible
    seg = np.hypot(np.diff(xs), np.diff(ys))
    visible = float(seg.sum())
    if visible < 1.0:
        return np.zeros(0, np.int64), np.zeros(0, np.int64), visible
    cum = np.concatenate([[0.0], np.cumsum(seg)])
    t = np.arange(0.5, visible, 1.0)
    xi = np.minimum(np.maximum(np.rint(np.interp(t, cum, xs)).astype(np.int64), 0), ww - 1)
    yi = np.minimum(np.maximum(np.rint(np.interp(t, cum, ys)).astype(np.int64), 0), hw - 1)
    return yi, xi, visible


def _make_rows(m: _Models, near_mask: np.ndarray, cfg: RowsConfig, grid: WorkGrid) -> list[Row]:
    """Filter the refined models into rows (support, crossings, shared support) in mask px."""
    hw, ww, sx, sy, H, W = grid.hw, grid.ww, grid.sx, grid.sy, grid.H, grid.W
    y0 = (hw - 1) / 2.0
    min_len = cfg.min_length_frac * hw
    cands = []
    for k in range(len(m)):
        span = _visible_span(m, int(k), hw, ww)
        if span is None:
            continue
        ys, xs = span
        yi, xi, visible = _samples(ys, xs, hw, ww)
        if visible < 1.0:
            continue
        hit = near_mask[yi, xi]
        covered = float(np.count_nonzero(hit))
        support = min(1.0, covered / visible)
        if covered < min_len or support < cfg.min_support:
            continue
        cands.append((covered, int(k), ys, xs, support, yi[hit], xi[hit], visible))

    # strongest first (evidence: covered length x support share); a row is kept when it crosses no
    # kept row below the vanishing-point zone and enough of its support is its own (not already
    # explained by a kept row: duplicates and lines bridging two rows are dropped)
    cands.sort(key=lambda c: -c[0] * c[4])
    grid = np.linspace(cfg.no_cross_top_frac * (hw - 1), hw - 1.0, 48)
    xgrid = m.x((grid - y0) / hw)[0] if cands else None
    claimed = np.zeros((hw, ww), np.uint8)
    claim_w = max(1, int(round(2 * cfg.claim_tol_frac * hw)) + 1)
    kept: list[tuple[float, int, np.ndarray, np.ndarray, float]] = []
    kept_x: list[tuple[np.ndarray, np.ndarray]] = []
    for covered, k, ys, xs, support, hy, hx, visible in cands:
        if cfg.no_cross_top_frac < 1.0:
            xk = xgrid[k]
            vis = (grid >= ys.min() - 0.5) & (grid <= ys.max() + 0.5) & (xk >= 0) & (xk <= ww - 1)
            crossing = False
            for xa, va in kept_x:
                both = vis & va
                if both.sum() >= 2:
                    d = xk[both] - xa[both]
                    if d.min() < -1.0 and d.max() > 1.0:
                        crossing = True
                        break
            if crossing:
                continue
        own = float(np.count_nonzero(claimed[hy, hx] == 0))
        if own < min_len or own < cfg.min_support * visible or own < cfg.min_own_share * covered:
            continue
        if cfg.no_cross_top_frac < 1.0:
            kept_x.append((xk, vis))
        pts = np.round(np.stack([xs, ys], axis=1) * 4).astype(np.int32)
        cv2.polylines(claimed, [pts], False, 1, claim_w, lineType=cv2.LINE_8, shift=2)
        kept.append((covered, k, ys, xs, support))

    rows = []
    yb = ((H - 0.5) * sy - 0.5 - y0) / hw  # the mask's bottom pixel row, in u
    xb_all = m.x(np.array([yb]))[0][:, 0] if kept else None
    for covered, k, ys, xs, support in kept:
        a = m.line[k, 1] / hw
        X = np.clip((xs + 0.5) / sx - 0.5, 0.0, W - 1.0)
        Y = np.clip((ys + 0.5) / sy - 0.5, 0.0, H - 1.0)
        pts = np.stack([X, Y], axis=1).astype(np.float32)
        angle = math.degrees(math.atan(-a * sy / sx))
        xb_w = float(xb_all[k])
        rows.append(Row(points=pts, angle_deg=float(angle), x_bottom=(xb_w + 0.5) / sx - 0.5,
                        confidence=float(support), curved=bool(m.c[k, 2] != 0.0), support_px=covered / sy))
    return rows
