"""Where the row stage's unmatched points lie on val (issue 15, row precision): outside the labelled
rows' span (a visible row the annotators did not draw, or a real false row beside the field) or
between labelled rows (a false row between rows, or a row placed more than the match tolerance off).

    python runs/false_rows_eval.py CACHE.npz [--green DATA_DIR]   # masks cached by runs/prior_eval.py cache

Points are those of ``lab.metrics.row_scores``' precision (lower half of the label frame, where the
label spacing is defined); "outside" = farther than the match tolerance beyond the outermost visible
label row at that image row.  Prints the pooled shares and the mean per-image precision with and
without the outside points.  With ``--green DATA_DIR`` (the cache's images, CRDLD layout) also whether
plant evidence separates them: per predicted row (frames with 3+ rows), the share of its points within
2 px of vegetation (``edge.row_ends.plant_map`` >= 0.5 on the image at 512 x 512) and that share over the
frame's median row, for rows mostly matched, mostly outside the labelled span, mostly between.
"""

from __future__ import annotations

import argparse
import math
import sys
from pathlib import Path

import cv2
import numpy as np

from edge.config import Config
from edge.pipeline import Pipeline
from edge.row_ends import plant_map
from lab import metrics


def _green_shares(img: Path, s: int, xp: np.ndarray, vp: np.ndarray, v: np.ndarray) -> np.ndarray:
    """(R,) share of each predicted row's visible points within 2 px of vegetation (NaN: < 10 points)."""
    im = cv2.resize(cv2.imread(str(img)), (s, s), interpolation=cv2.INTER_AREA)
    veg = cv2.dilate((plant_map(im, (s, s)) >= 0.5).astype(np.uint8), np.ones((5, 5), np.uint8)) > 0
    out = np.full(xp.shape[0], np.nan)
    for k in range(xp.shape[0]):
        if vp[k].sum() >= 10:
            out[k] = veg[v[vp[k]].astype(int), np.clip(np.rint(xp[k, vp[k]]).astype(int), 0, s - 1)].mean()
    return out


def main() -> int:
    ap = argparse.ArgumentParser()
    ap.add_argument("cache", type=Path)
    ap.add_argument("--green", type=Path, help="the cache's data folder (image/): plant evidence per row")
    a = ap.parse_args()
    z = np.load(a.cache)
    pipe = Pipeline(Config())
    s, fw = int(z["size"]), int(z["frame_w"])
    n_pts = n_fp = n_out = n_betw = 0
    p_all, p_in = [], []
    kinds: dict[str, list[tuple[float, float]]] = {"matched": [], "outside": [], "between": []}
    for i in range(len(z["masks"])):
        m = z["masks"][i].astype(np.float32)
        gt = np.unpackbits(z["gts"][i])[: s * s].reshape(s, s)
        rows = [] if z["no_rows"][i] else [r.scaled(s / fw, 1.0) for r in pipe.rows(m, (fw, s))]
        g = metrics.gt_rows_from_label(gt)
        if len(g) < 2 or not rows:
            continue
        v = np.arange(math.ceil(0.5 * s), s, dtype=np.float64)
        xg, vg = metrics._row_samples(g, v, s)
        xp, vp = metrics._row_samples(rows, v, s)
        d = metrics._spacing(xg)
        ok = np.isfinite(d)
        tol = metrics.MATCH_FRAC * np.where(ok, d, 1.0)
        psel = vp & ok[None, :]
        if not psel.any():
            continue
        near = np.where(vg[None, :, :], np.abs(xp[:, None, :] - xg[None, :, :]), np.inf).min(axis=1)
        fp = psel & (near > tol[None, :])
        lo = np.where(vg, xg, np.inf).min(axis=0)
        hi = np.where(vg, xg, -np.inf).max(axis=0)
        out = fp & ((xp < (lo - tol)[None, :]) | (xp > (hi + tol)[None, :]))
        n_pts += int(psel.sum())
        n_fp += int(fp.sum())
        n_out += int(out.sum())
        n_betw += int((fp & ~out).sum())
        p_all.append(1.0 - fp.sum() / psel.sum())
        keep = psel & ~out
        p_in.append(1.0 - (fp & ~out).sum() / max(1, keep.sum()))
        if a.green is not None and len(rows) >= 3:
            gs = _green_shares(a.green / "image" / str(z["names"][i]), s, xp, vp, v)
            med = float(np.nanmedian(gs)) if np.isfinite(gs).any() else np.nan
            for k in range(len(rows)):
                n_k = int(psel[k].sum())
                if n_k < 10 or not np.isfinite(gs[k]):
                    continue
                f_out, f_betw = out[k].sum() / n_k, (fp[k] & ~out[k]).sum() / n_k
                kind = "outside" if f_out > 0.5 else "between" if f_betw > 0.5 else "matched"
                kinds[kind].append((float(gs[k]), float(gs[k]) / max(med, 1e-6)))
    print(f"{a.cache}: {len(p_all)} images, {n_pts} predicted points, unmatched {n_fp} ({n_fp / n_pts:.4f}): "
          f"outside the labelled span {n_out} ({n_out / max(1, n_fp):.2f} of them), between labelled rows {n_betw}")
    print(f"mean per-image precision {np.mean(p_all):.4f}; without the points outside the labelled span {np.mean(p_in):.4f}")
    for kind, vals in kinds.items() if a.green is not None else ():
        g = np.array(vals).reshape(-1, 2)
        if g.size:
            print(f"{kind:8s} rows {g.shape[0]:4d}: on vegetation median {np.median(g[:, 0]):.3f}; over the frame's median row: "
                  f"median {np.median(g[:, 1]):.2f}, p10 {np.percentile(g[:, 1], 10):.2f}, share under 0.3 {np.mean(g[:, 1] < 0.3):.3f}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
