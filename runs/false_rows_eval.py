"""Where the row stage's unmatched points lie on val (issue 15, row precision): outside the labelled
rows' span (a visible row the annotators did not draw, or a real false row beside the field) or
between labelled rows (a false row between rows, or a row placed more than the match tolerance off).

    python runs/false_rows_eval.py CACHE.npz      # masks cached by runs/prior_eval.py cache

Points are those of ``lab.metrics.row_scores``' precision (lower half of the label frame, where the
label spacing is defined); "outside" = farther than the match tolerance beyond the outermost visible
label row at that image row.  Prints the pooled shares and the mean per-image precision with and
without the outside points.
"""

from __future__ import annotations

import math
import sys
from pathlib import Path

import numpy as np

from edge.config import Config
from edge.pipeline import Pipeline
from lab import metrics


def main() -> int:
    z = np.load(Path(sys.argv[1]))
    pipe = Pipeline(Config())
    s, fw = int(z["size"]), int(z["frame_w"])
    n_pts = n_fp = n_out = n_betw = 0
    p_all, p_in = [], []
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
    print(f"{sys.argv[1]}: {len(p_all)} images, {n_pts} predicted points, unmatched {n_fp} ({n_fp / n_pts:.4f}): "
          f"outside the labelled span {n_out} ({n_out / max(1, n_fp):.2f} of them), between labelled rows {n_betw}")
    print(f"mean per-image precision {np.mean(p_all):.4f}; without the points outside the labelled span {np.mean(p_in):.4f}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
