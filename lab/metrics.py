"""Evaluation metrics for crop-row masks and rows, per image and aggregated.

All metrics are computed in the ground-truth label's pixel frame (x right, y down, origin top-left).
A prediction of another size is resized to the label (probabilities: bilinear; uint8/bool: nearest)
before thresholding, and predicted rows are scaled with ``Row.scaled``.

Definitions (units in brackets):

* ``accuracy`` [0..1]: share of pixels where the HARD (thresholded) prediction equals the label.
* ``iou`` [0..1]: |P & G| / |P | G| of the row class on HARD masks (threshold applied, not the soft
  IoU on probabilities); 1.0 when both masks are empty.
* ``angle_error_deg`` [true degrees] -- the ICRA 2022 paper's angle metric as its text defines it:
  each mask (prediction and label) is skeletonized, a standard Hough transform gives candidate lines,
  DBSCAN clusters the candidates' angles (1-D, ``eps = cluster_eps_deg``, min_samples 1) and each
  cluster gives one row angle, its candidate nearest vertical; a second DBSCAN over the union of the
  label's and the prediction's row angles (``eps = pair_eps_deg``, min_samples 2) forms pairs (a
  cluster holding several angles of each side is split into one-to-one label/prediction pairs by least
  total difference, so that identical masks score 0), and the error is the mean of
  |theta_max - theta_min| over the pairs.
  It is undefined (None) when no such cluster exists, which silently favours a model that detects
  nothing: always report ``angle_defined_share`` next to it.  NOTE: the authors' published code
  divides this mean by 10 and uses a soft IoU on probabilities; we follow the paper's text (true
  degrees, hard IoU).  Angles are from vertical, + = far end to the right.  The Hough resolution is
  ``theta_res_deg`` (1 degree by default, as in the paper's OpenCV call), so the metric is quantised
  at about that resolution and picking the candidate nearest vertical biases each angle towards 0 by
  up to about one resolution step.
* ``crda`` [0..1] -- Crop Row Detection Accuracy (Vidovic, Cupec, Hocenski 2016):
  CRDA = 1/N sum_(i, v) s(u_iv, u*_iv, d*_v), s = max(0, 1 - ((u - u*) / (0.1 d*_v))^2),
  over every image row v of the LOWER HALF of the image (v >= H / 2) and every ground-truth row i
  visible at v (N such points); u* is the ground-truth row's x at v, u the x of the predicted row
  matched to it (one-to-one, Hungarian assignment maximising the summed score; s = 0 for an unmatched
  row or where the predicted row is not visible), d*_v the ground-truth spacing of adjacent rows at v
  (median over adjacent pairs of all ground-truth rows, extrapolated where they leave the image;
  perspective keeps this spacing nearly constant along an image row).  Undefined with fewer than two
  ground-truth rows.  Ground-truth rows are fitted from the label mask (``gt_rows_from_label``).
* ``row_precision`` / ``row_recall`` [0..1]: over the same points (lower half, every image row), a
  predicted row point counts as correct when a ground-truth row point of the same image row lies
  within 0.2 d*_v of it; recall is the share of ground-truth row points with a predicted point within
  0.2 d*_v.  Precision is undefined without predicted points, recall without ground-truth points (and
  both without d*, i.e. fewer than two ground-truth rows; precision is 0 when the label has no rows
  but the prediction has).
* centre row: the ground-truth row nearest the image centre at the bottom (x at y = H - 1 closest to
  (W - 1) / 2); its prediction is the predicted row with the least mean |dx| / d*_v over the lower
  half; a HIT when that mean is <= 0.2.  For hits: ``centre_angle_err_deg`` = |angle difference|
  [degrees], ``centre_x_err_px`` = |x_bottom difference| [label px].
"""

from __future__ import annotations

import math
import warnings
from dataclasses import asdict, dataclass, fields

import cv2
import numpy as np
from scipy.optimize import linear_sum_assignment
from skimage.morphology import skeletonize

from edge.config import RowsConfig
from edge.rows import MaskError, Row, binarize, dbscan_precomputed, extract_rows
from lab.labels import label_rows

__all__ = ["ImageMetrics", "image_metrics", "aggregate", "gt_rows_from_label", "pixel_scores",
           "paper_angle_error", "row_scores"]

SIGMA_CRDA = 0.1       # CRDA tolerance, share of the row spacing (Vidovic et al. 2016)
MATCH_FRAC = 0.2       # row precision / recall / centre hit tolerance, share of the row spacing


@dataclass(frozen=True)
class ImageMetrics:
    """All metrics of one image (see the module docstring for definitions; None = undefined)."""

    accuracy: float
    iou: float
    angle_error_deg: float | None
    angle_pairs: int
    crda: float | None
    row_precision: float | None
    row_recall: float | None
    centre_hit: bool | None            # None: the label has no rows
    centre_angle_err_deg: float | None
    centre_x_err_px: float | None
    n_gt_rows: int
    n_pred_rows: int
    name: str = ""
    category: str = ""

    def as_dict(self) -> dict:
        return asdict(self)


# ----------------------------------------------------------------------------------------------------
# pixels


def pixel_scores(pred_bin: np.ndarray, gt_bin: np.ndarray) -> tuple[float, float]:
    """(accuracy, IoU) of two HARD (bool) masks of one shape."""
    if pred_bin.shape != gt_bin.shape:
        raise MaskError(f"pred and gt masks differ in shape: {pred_bin.shape} vs {gt_bin.shape}")
    acc = float(np.mean(pred_bin == gt_bin))
    union = int(np.count_nonzero(pred_bin | gt_bin))
    inter = int(np.count_nonzero(pred_bin & gt_bin))
    return acc, (1.0 if union == 0 else inter / union)


# ----------------------------------------------------------------------------------------------------
# the paper's angle error


def hough_row_angles(binary: np.ndarray, votes_frac: float = 0.12, theta_res_deg: float = 1.0,
                     cluster_eps_deg: float = 2.0) -> np.ndarray:
    """Row angles (degrees from vertical, + = far end right) of a hard mask, the paper's way:
    skeleton -> Hough lines -> DBSCAN over angles -> per cluster the candidate nearest vertical."""
    if not binary.any():
        return np.zeros(0)
    skel = skeletonize(binary).view(np.uint8) * np.uint8(255)
    votes = max(6, int(round(votes_frac * binary.shape[0])))
    lines = cv2.HoughLines(skel, 1.0, math.radians(theta_res_deg), votes)
    if lines is None:
        return np.zeros(0)
    theta = np.asarray(lines, dtype=np.float64).reshape(-1, 2)[:, 1]
    phi = np.degrees(np.where(theta < np.pi / 2, theta, theta - np.pi))
    labels = dbscan_precomputed(np.abs(phi[:, None] - phi[None, :]), eps=cluster_eps_deg, min_samples=1)
    out = []
    for lab in np.unique(labels):
        members = phi[labels == lab]
        out.append(float(members[np.argmin(np.abs(members))]))
    return np.sort(np.array(out))


def paper_angle_error(pred_bin: np.ndarray, gt_bin: np.ndarray, votes_frac: float = 0.12,
                      theta_res_deg: float = 1.0, cluster_eps_deg: float = 2.0, pair_eps_deg: float = 5.0
                      ) -> tuple[float | None, int]:
    """(mean |theta_max - theta_min| over matched angle clusters [degrees] or None, number of pairs)."""
    a_gt = hough_row_angles(gt_bin, votes_frac, theta_res_deg, cluster_eps_deg)
    a_pr = hough_row_angles(pred_bin, votes_frac, theta_res_deg, cluster_eps_deg)
    if a_gt.size == 0 or a_pr.size == 0:
        return None, 0
    ang = np.concatenate([a_gt, a_pr])
    src = np.concatenate([np.zeros(a_gt.size, bool), np.ones(a_pr.size, bool)])
    labels = dbscan_precomputed(np.abs(ang[:, None] - ang[None, :]), eps=pair_eps_deg, min_samples=2)
    errs: list[float] = []
    for lab in np.unique(labels[labels >= 0]):
        g = ang[(labels == lab) & ~src]
        p = ang[(labels == lab) & src]
        if g.size and p.size:
            # a cluster holding several angles of each side is split into one-to-one pairs
            r, c = linear_sum_assignment(np.abs(g[:, None] - p[None, :]))
            errs.extend(float(max(g[i], p[j]) - min(g[i], p[j])) for i, j in zip(r, c, strict=True))
    if not errs:
        return None, 0
    return float(np.mean(errs)), len(errs)


# ----------------------------------------------------------------------------------------------------
# row-level metrics


def gt_rows_from_label(label_mask: np.ndarray) -> list[Row]:
    """Ground-truth rows of a label mask (uint8 0..255 thresholded at 127, bool or 0/1).

    A simple fit of its own (``lab.labels.label_rows``: connected components, least squares), not the
    row extraction under test, so that tuning ``edge.rows`` cannot move the ground truth.
    """
    return label_rows(label_mask)


def _row_samples(rows: list[Row], v: np.ndarray, width: int) -> tuple[np.ndarray, np.ndarray]:
    """(R, V) x of each row at image rows v (extrapolated) and whether the row is visible there."""
    if not rows:
        return np.zeros((0, v.size)), np.zeros((0, v.size), bool)
    x = np.stack([r.x_at(v) for r in rows])
    vis = np.zeros_like(x, dtype=bool)
    for k, r in enumerate(rows):
        y_lo, y_hi = float(r.points[:, 1].min()), float(r.points[:, 1].max())
        vis[k] = (v >= y_lo - 0.5) & (v <= y_hi + 0.5)
    vis &= (x >= -0.5) & (x <= width - 0.5)
    return x, vis


def _spacing(x_gt: np.ndarray) -> np.ndarray:
    """d*_v: median adjacent ground-truth row spacing at each image row (NaN with < 2 rows)."""
    if x_gt.shape[0] < 2:
        return np.full(x_gt.shape[1], np.nan)
    gaps = np.diff(np.sort(x_gt, axis=0), axis=0)
    gaps = np.where(gaps > 1.0, gaps, np.nan)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", RuntimeWarning)  # all-NaN columns: no spacing there
        return np.nanmedian(gaps, axis=0)


@dataclass(frozen=True)
class RowScores:
    crda: float | None
    precision: float | None
    recall: float | None
    centre_hit: bool | None
    centre_angle_err_deg: float | None
    centre_x_err_px: float | None


def row_scores(pred_rows: list[Row], gt_rows: list[Row], height: int, width: int,
               band: tuple[float, float] = (0.5, 1.0)) -> RowScores:
    """CRDA, row precision/recall and centre-row error of rows in one (label) frame.

    band: the share of the image height evaluated, (0.5, 1.0) = the lower half (every image row v with
    band[0] * H <= v <= band[1] * H - 1).
    """
    v = np.arange(math.ceil(band[0] * height), int(band[1] * height), dtype=np.float64)
    v = v[v <= height - 1]
    xg, vg = _row_samples(gt_rows, v, width)
    xp, vp = _row_samples(pred_rows, v, width)
    d = _spacing(xg) if len(gt_rows) >= 2 else np.full(v.size, np.nan)
    n_pr_pts = int(vp.sum())

    # precision / recall over points
    precision = recall = None
    dok = np.isfinite(d)
    if not gt_rows:
        precision = 0.0 if n_pr_pts else None
    elif dok.any():
        tol = MATCH_FRAC * d
        gsel = vg & dok[None, :]
        psel = vp & dok[None, :]
        if xp.shape[0] and xg.shape[0]:
            diff = np.abs(xp[:, None, :] - xg[None, :, :])  # (P, G, V)
            both_p = np.where(vg[None, :, :], diff, np.inf).min(axis=1)  # nearest visible gt per pred pt
            both_g = np.where(vp[:, None, :], diff, np.inf).min(axis=0)  # nearest visible pred per gt pt
            tp_p = int(np.count_nonzero((both_p <= tol[None, :]) & psel))
            tp_g = int(np.count_nonzero((both_g <= tol[None, :]) & gsel))
        else:
            tp_p = tp_g = 0
        precision = tp_p / int(psel.sum()) if psel.any() else None
        recall = tp_g / int(gsel.sum()) if gsel.any() else None

    # CRDA with a one-to-one assignment maximising the summed score
    crda = None
    gsel = vg & dok[None, :]
    if len(gt_rows) >= 2 and gsel.any():
        total = 0.0
        if xp.shape[0]:
            z = (xp[:, None, :] - xg[None, :, :]) / (SIGMA_CRDA * np.where(dok, d, 1.0))[None, None, :]
            s = np.maximum(0.0, 1.0 - z * z) * (gsel[None, :, :] & vp[:, None, :])
            score = s.sum(axis=2)  # (P, G)
            r, c = linear_sum_assignment(-score)
            total = float(score[r, c].sum())
        crda = total / int(gsel.sum())

    # centre row
    hit = ang_err = x_err = None
    if gt_rows:
        hit = False
        ci = int(np.argmin([abs(float(g.x_at(height - 1.0)) - (width - 1) / 2.0) for g in gt_rows]))
        sel = vg[ci] & dok
        if pred_rows and sel.any():
            off = np.abs(xp[:, sel] - xg[ci, sel][None, :]) / d[sel][None, :]
            off = np.where(vp[:, sel], off, np.inf)
            with np.errstate(invalid="ignore"):
                mean_off = np.where(np.isfinite(off).all(axis=1), off.mean(axis=1), np.inf)
            j = int(np.argmin(mean_off))
            if mean_off[j] <= MATCH_FRAC:
                hit = True
                ang_err = abs(pred_rows[j].angle_deg - gt_rows[ci].angle_deg)
                x_err = abs(pred_rows[j].x_bottom - gt_rows[ci].x_bottom)
    return RowScores(crda, precision, recall, hit, ang_err, x_err)


def rows_through_one_point(rows: list[Row], height: int, width: int, samples: int = 200) -> list[Row] | None:
    """Straight rows redrawn through their common point: what they would be if they met exactly.

    On flat ground straight crop rows are parallel, so in the image they meet at one (vanishing) point,
    and a ground-plane homography keeps them meeting at one point. Each row's least-squares line
    x = a + b y keeps its slope b; the point (x_v, y_v) that the lines pass closest to (least squares
    over a) is found, and each row becomes x = x_v + b (y - y_v), sampled from the bottom border up
    and clipped to the image. Rows with (nearly) one slope are parallel in the image and are returned
    as their own lines.

    Parameters
    ----------
    rows : list of Row
        Straight rows in image px (x right, y down), e.g. a label's (``gt_rows_from_label``).
    height, width : int
        The image size, px.

    Returns
    -------
    list of Row or None
        The redrawn rows (near -> far, ``x_bottom`` at y = height - 1), or None with fewer than 3 rows,
        a curved one, or fewer than 2 redrawn rows inside the image.

    Examples
    --------
    >>> import numpy as np
    >>> from edge.rows import Row
    >>> def line(xb, xt):  # a row from (xb, 511) to (xt, 0)
    ...     p = np.array([[xb, 511.0], [xt, 0.0]], np.float32)
    ...     return Row(points=p, angle_deg=0.0, x_bottom=xb, confidence=1.0, curved=False)
    >>> rows = [line(100, 256), line(260, 260), line(412, 256)]  # the middle one 4 px off at the top
    >>> met = rows_through_one_point(rows, 512, 512)
    >>> [round(float(r.x_at(0.0)), 1) for r in met]  # now all through one point
    [257.3, 257.3, 257.3]
    >>> round(label_limit_crda(rows, 512, 512), 3)  # what meeting exactly costs against these rows
    0.971
    """
    if len(rows) < 3 or any(r.curved for r in rows):
        return None
    ab = []
    for r in rows:
        p = r.points.astype(np.float64)
        ab.append(np.linalg.lstsq(np.stack([np.ones(len(p)), p[:, 1]], 1), p[:, 0], rcond=None)[0])
    ab = np.array(ab)
    ys = np.linspace(height - 1.0, 0.0, samples)
    if np.ptp(ab[:, 1]) < 1e-6:  # parallel in the image: they meet at infinity already
        lines = [(a, b, 0.0) for a, b in ab]
    else:
        xv, yv = np.linalg.lstsq(np.stack([np.ones(len(ab)), -ab[:, 1]], 1), ab[:, 0], rcond=None)[0]
        lines = [(xv, b, yv) for b in ab[:, 1]]
    out = []
    for x0, b, y0 in lines:
        xs = x0 + b * (ys - y0)
        m = (xs >= 0) & (xs <= width - 1)
        if m.sum() >= 2:
            out.append(Row(points=np.stack([xs[m], ys[m]], 1).astype(np.float32),
                           angle_deg=float(math.degrees(math.atan(-b))), x_bottom=float(x0 + b * (height - 1.0 - y0)),
                           confidence=1.0, curved=False))
    return out if len(out) >= 2 else None


def label_limit_crda(gt_rows: list[Row], height: int, width: int) -> float | None:
    """CRDA of a label's own rows redrawn through one point (``rows_through_one_point``) against the
    label: how much of CRDA the annotators' line errors cost a detector whose straight rows meet
    exactly, as parallel rows on flat ground do. None where that is undefined (fewer than 3 straight
    rows, or CRDA undefined)."""
    met = rows_through_one_point(gt_rows, height, width)
    return None if met is None else row_scores(met, gt_rows, height, width).crda


# ----------------------------------------------------------------------------------------------------
# per image and aggregate


def _pred_to_gt_frame(pred: np.ndarray, shape: tuple[int, int]) -> np.ndarray:
    if pred.ndim == 3 and pred.shape[2] == 1:
        pred = pred[:, :, 0]
    if pred.shape == shape:
        return pred
    h, w = shape
    if pred.dtype in (np.float16, np.float32, np.float64):
        return cv2.resize(pred.astype(np.float32), (w, h), interpolation=cv2.INTER_LINEAR)
    if pred.dtype == np.bool_:
        return cv2.resize(pred.view(np.uint8), (w, h), interpolation=cv2.INTER_NEAREST).astype(bool)
    return cv2.resize(pred, (w, h), interpolation=cv2.INTER_NEAREST)


def image_metrics(pred_prob_or_mask: np.ndarray, gt_mask: np.ndarray, threshold: float = 0.5,
                  pred_rows: list[Row] | None = None, gt_rows: list[Row] | None = None,
                  name: str = "", category: str = "", cfg: RowsConfig | None = None) -> ImageMetrics:
    """Every metric of one image.

    pred_prob_or_mask: (h, w) float probabilities, or uint8/bool mask, any size (resized to the label).
    gt_mask: (H, W) label (uint8 0..255 thresholded at 127, bool or 0/1).
    pred_rows: rows in the PREDICTION's pixel frame (default: ``extract_rows(pred, cfg, threshold)``);
    gt_rows: rows in the label frame (default: ``gt_rows_from_label(gt_mask)``).
    Raises MaskError (naming pred or gt) on a bad mask.
    """
    gt_bin = binarize(gt_mask, 0.5, name="gt_mask")
    binarize(pred_prob_or_mask, threshold, name="pred")  # validates dtype / shape / range
    H, W = gt_bin.shape
    pred = pred_prob_or_mask[:, :, 0] if pred_prob_or_mask.ndim == 3 else pred_prob_or_mask
    pred_bin = binarize(_pred_to_gt_frame(pred, (H, W)), threshold, name="pred")
    acc, iou = pixel_scores(pred_bin, gt_bin)
    ang, pairs = paper_angle_error(pred_bin, gt_bin)

    if gt_rows is None:
        gt_rows = gt_rows_from_label(gt_mask)
    if pred_rows is None:
        pred_rows = extract_rows(pred, cfg, threshold)
    ph, pw = pred.shape[:2]
    if (ph, pw) != (H, W):
        pred_rows = [r.scaled(W / pw, H / ph) for r in pred_rows]
    rs = row_scores(pred_rows, gt_rows, H, W)
    return ImageMetrics(accuracy=acc, iou=iou, angle_error_deg=ang, angle_pairs=pairs, crda=rs.crda,
                        row_precision=rs.precision, row_recall=rs.recall, centre_hit=rs.centre_hit,
                        centre_angle_err_deg=rs.centre_angle_err_deg, centre_x_err_px=rs.centre_x_err_px,
                        n_gt_rows=len(gt_rows), n_pred_rows=len(pred_rows), name=name, category=category)


def _mean(vals: list) -> float | None:
    v = [float(x) for x in vals if x is not None]
    return float(np.mean(v)) if v else None


def aggregate(items: list[ImageMetrics]) -> dict:
    """Means over images (undefined values skipped), with the share of images each is defined on.

    Keys: n_images; accuracy, iou (means); angle_error_deg (mean over images where defined) and
    angle_defined_share; crda, crda_defined_share; row_precision, row_recall (means of per-image
    values) and their defined shares; centre_hit_rate (hits / images whose label has rows),
    centre_angle_err_deg and centre_x_err_px (means over hits); n_gt_rows, n_pred_rows (means).
    """
    n = len(items)
    out: dict = {"n_images": n}
    if n == 0:
        return out
    col = {f.name: [getattr(m, f.name) for m in items] for f in fields(ImageMetrics)}
    out["accuracy"] = _mean(col["accuracy"])
    out["iou"] = _mean(col["iou"])
    out["angle_error_deg"] = _mean(col["angle_error_deg"])
    out["angle_defined_share"] = sum(x is not None for x in col["angle_error_deg"]) / n
    for key in ("crda", "row_precision", "row_recall"):
        out[key] = _mean(col[key])
        out[f"{key}_defined_share"] = sum(x is not None for x in col[key]) / n
    with_rows = [h for h in col["centre_hit"] if h is not None]
    out["centre_hit_rate"] = (sum(bool(h) for h in with_rows) / len(with_rows)) if with_rows else None
    out["centre_angle_err_deg"] = _mean(col["centre_angle_err_deg"])
    out["centre_x_err_px"] = _mean(col["centre_x_err_px"])
    out["n_gt_rows"] = _mean(col["n_gt_rows"])
    out["n_pred_rows"] = _mean(col["n_pred_rows"])
    return out
