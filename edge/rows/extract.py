"""The whole chain: a row mask in, rows out (steps 1-8, see the package docstring)."""

from __future__ import annotations

from dataclasses import replace

import cv2
import numpy as np
from skimage.morphology import skeletonize

from edge.config import RowsConfig
from edge.rows.centres import _points_image, _run_centres, _subpixel_x
from edge.rows.clustering import _leaders, dbscan_precomputed
from edge.rows.fan import _fan_rows, _to_mask_px, _vanishing_point
from edge.rows.fit import _make_rows, _Models, _refine
from edge.rows.frame import to_frame
from edge.rows.geometry import Centres, WorkGrid
from edge.rows.hough import _hough_candidates, _hough_directed
from edge.rows.prior import apply_prior
from edge.rows.row import Row
from edge.rows.threshold import _work_maps, binarize


def extract_rows(mask: np.ndarray, cfg: RowsConfig | None = None, threshold: float = 0.5) -> list[Row]:
    """Rows in a row mask, sorted by x_bottom (left to right).

    Parameters
    ----------
    mask : (H, W) ndarray
        Row mask: uint8 (0/255 or 0/1), bool, or float probabilities in [0, 1]. A trailing channel
        axis of size 1 is accepted.
    cfg : RowsConfig, optional
        The rows stage's settings (default: ``RowsConfig()``).
    threshold : float, optional
        Probability above which a pixel is on, in (0, 1); the pipeline passes
        ``threshold_share`` x the model card's threshold.

    Returns
    -------
    rows : list of Row
        In the mask's pixel frame (x right, y down, origin top-left, pixel centres at integers);
        empty for an empty or featureless mask.

    Raises
    ------
    MaskError
        The mask has a wrong dtype, shape or values (the message names the problem).

    Examples
    --------
    >>> import cv2, numpy as np
    >>> from edge.rows import extract_rows
    >>> mask = np.zeros((256, 256), np.uint8)
    >>> for x in (64, 128, 192):
    ...     _ = cv2.line(mask, (x, 255), (x, 0), 255, 7)
    >>> rows = extract_rows(mask)
    >>> [round(r.x_bottom) for r in rows]
    [64, 128, 192]
    >>> [abs(round(r.angle_deg, 1)) for r in rows]
    [0.0, 0.0, 0.0]
    """
    cfg = cfg or RowsConfig()
    binary = binarize(mask, threshold)
    H, W = binary.shape
    if H < 8 or W < 8 or not binary.any():
        return []
    if mask.ndim == 3:
        mask = mask[:, :, 0]
    on, wmap, strength, sx, sy = _work_maps(mask, binary, threshold, cfg)
    hw, ww = on.shape
    if cfg.centres == "skeleton":
        ys, xs = np.nonzero(skeletonize(on))
        px, py = _subpixel_x(wmap, xs, ys), ys.astype(np.float64)
        slope = np.full(px.size, np.nan)
    else:
        px, py, slope, n_c = _run_centres(on, wmap, max(2, int(round(cfg.max_run_frac * hw))))
    if py.size < max(4, 0.5 * cfg.min_length_frac * hw):
        return []
    y0 = (hw - 1) / 2.0
    pu = (py - y0) / hw

    votes = max(6, int(round(cfg.hough_votes_frac * hw)))
    if cfg.centres == "skeleton":
        lines = _hough_candidates(_points_image(px, py, hw, ww), votes, cfg.max_candidates, cfg.max_angle_deg)
    else:
        # votes on a coarser grid (rho cells of 1 / hs working px; still one point per px of row length,
        # so the same vote threshold); the fits stay at full size
        hs = float(cfg.hough_scale)
        lines = _hough_directed(px * hs if hs != 1.0 else px, py * hs if hs != 1.0 else py, slope, votes,
                                cfg.max_candidates, cfg.max_angle_deg, cfg.hough_dir_tol_deg)
        if hs != 1.0 and lines.shape[0]:
            lines[:, 0] /= hs
        # the filled-in points served the votes; fits use the run centres (as accurate, less work)
        px, py, slope, pu = px[:n_c], py[:n_c], slope[:n_c], pu[:n_c]
    if lines.shape[0] == 0:
        return []

    tol = max(1.5, cfg.assign_tol_frac * hw)
    rho, theta = lines[:, 0], lines[:, 1]
    cos_t, sin_t = np.cos(theta), np.sin(theta)
    # support of every candidate line: centre points within tol, (L, N)
    near = np.abs(px.astype(np.float32)[None, :] * cos_t.astype(np.float32)[:, None]
                  + py.astype(np.float32)[None, :] * sin_t.astype(np.float32)[:, None]
                  - rho.astype(np.float32)[:, None]) <= tol
    n_sup = near.sum(axis=1)
    ok = n_sup >= 2
    if not ok.any():
        return []
    theta, cos_t, sin_t, rho, near, n_sup = theta[ok], cos_t[ok], sin_t[ok], rho[ok], near[ok], n_sup[ok]
    y_c = (near @ py) / n_sup  # support centre height of each candidate
    phi = np.where(theta < np.pi / 2, theta, theta - np.pi)

    # DBSCAN distance: max(angle gap / eps_angle, x gap at the pair's mean support height / eps_x)
    y_ref = 0.5 * (y_c[:, None] + y_c[None, :])
    x_i = (rho[:, None] - y_ref * sin_t[:, None]) / cos_t[:, None]  # cos > 0.17 for |phi| <= 80 deg
    x_j = (rho[None, :] - y_ref * sin_t[None, :]) / cos_t[None, :]
    gap = np.abs(x_i - x_j) / max(1.0, cfg.cluster_gap_frac * ww)
    dang = np.abs(np.degrees(phi[:, None] - phi[None, :])) / cfg.cluster_angle_deg
    dist = np.maximum(gap, dang)
    if cfg.clustering == "dbscan":
        labels = dbscan_precomputed(dist, eps=1.0, min_samples=1)
        # representative of each cluster: its strongest line (OpenCV returns lines by votes, descending)
        _, first = np.unique(labels, return_index=True)
        first = np.sort(first)
    else:
        first = _leaders(dist)
    beta = -sin_t[first] / cos_t[first]          # x = alpha + beta y
    alpha = rho[first] / cos_t[first]
    c = np.stack([alpha + beta * y0, beta * hw, np.zeros_like(beta)], axis=1)
    init = _Models(c, c[:, :2].copy(), np.full(first.size, -0.5), np.full(first.size, 0.5), n_sup[first])

    grid = WorkGrid(hw, ww, sx, sy, H, W)
    pts = Centres(px, py, pu, slope if cfg.centres == "runs" else None)
    m = _refine(pts, init, tol, cfg, grid)
    r = max(1, int(round(cfg.cover_tol_frac * hw)))  # mask within r px (a disc) of a step covers it
    near_mask = cv2.dilate(on.view(np.uint8), cv2.getStructuringElement(cv2.MORPH_ELLIPSE, (2 * r + 1, 2 * r + 1))) > 0
    rows = _make_rows(m, near_mask, cfg, grid)
    curved_share = sum(r.support_px for r in rows if r.curved) / max(1e-9, sum(r.support_px for r in rows))
    straight = [r.scaled(sx, sy) for r in rows if not r.curved]
    vp = None
    if cfg.vanishing_point and len(straight) >= 3 and curved_share <= cfg.vp_max_curved_share:
        vp = _vanishing_point(straight, cfg, hw)
        if vp is not None:
            fan = _fan_rows(strength, near_mask, vp, cfg, threshold, grid, pts, straight)
            if fan:
                rows = [_to_mask_px(r, sx, sy, W, H) for r in fan]
    if cfg.row_prior:  # step 9: regular spacing (drop rows between rows, fill gaps, centre on bands)
        rows = apply_prior(rows, strength, near_mask, vp, cfg, threshold, grid)
    if (hw, ww) != (H, W):  # ends on the working grid's borders onto the mask's, x_bottom on its line
        rows = [_on_mask_borders(r, (hw, ww), (H, W)) for r in rows]
    rows.sort(key=lambda r: r.x_bottom)
    return rows


def _on_mask_borders(row: Row, work_hw: tuple[int, int], mask_hw: tuple[int, int]) -> Row:
    """A row in mask px found on a smaller working grid, its ends on the grid's borders moved onto the
    mask's (``edge.rows.frame.to_frame``) and ``x_bottom`` where its polyline meets y = H - 1."""
    (hw, ww), (H, W) = work_hw, mask_hw
    r = to_frame(row.scaled(ww / W, hw / H), (hw, ww), (W, H))
    return replace(r, x_bottom=float(r.x_at(H - 1.0)))
