"""Where the rows of young lettuce on real soil (the suite's soil:lettuce, the one condition where the classical
baseline is ahead) are lost: per matched row (CRDA's assignment), the signed offset from the label row, outward
from the image centre = +, in row spacings, mean over the lower half, for the shipped model and the baseline,
split into the centre row and side rows; and the share of label points left without a row.

    python runs/s36/lettuce_rows.py [PROFILE] [--real-soil]      (repository root, venv active)
"""
import sys
from pathlib import Path

import numpy as np
from scipy.optimize import linear_sum_assignment

from edge.config import load_config
from lab import metrics, suite
from lab.evaluate import Evaluator, list_labelled
from lab.suite import load_item

prof = sys.argv[1] if len(sys.argv) > 1 and not sys.argv[1].startswith("--") else "lettuce"
folder = suite.rendered_set(prof, 20, Path("/work/data/suite-render"))
items = [(*load_item(ip, lp), ip.name) for ip, lp in list_labelled(folder)]
if "--real-soil" in sys.argv:
    base = [load_item(ip, lp)[0] for ip, lp in list_labelled(Path("../shared/crdld/val"))]
    items = suite.on_real_soil(items, base, prof)
ev = Evaluator(load_config(None), ["tiles"], True, 512, 16 / 9)
v = np.arange(256, 512, dtype=float)
acc = {}
for bgr, lab, _ in items:
    gr = metrics.gt_rows_from_label(lab)
    if len(gr) < 2:
        continue
    out = ev.predict(bgr)
    xg, vg = metrics._row_samples(gr, v, 512)
    d = metrics._spacing(xg)
    ok = np.isfinite(d)
    ci = int(np.argmin([abs(float(g.x_at(511.0)) - 255.5) for g in gr]))
    for method, (_, rows, _) in out.items():
        a = acc.setdefault(method, {"centre": [], "side": [], "abs_c": [], "abs_s": [], "crda": [], "unmatched": []})
        a["crda"].append(metrics.row_scores(rows, gr, 512, 512).crda)
        xp, vp = metrics._row_samples(rows, v, 512)
        gsel = vg & ok[None]
        if not xp.shape[0]:
            a["unmatched"].append(1.0)
            continue
        z = (xp[:, None] - xg[None]) / (0.1 * np.where(ok, d, 1))[None, None]
        s = np.maximum(0, 1 - z * z) * (gsel[None] & vp[:, None])
        r, c = linear_sum_assignment(-s.sum(2))
        matched = set()
        for i, j in zip(r, c, strict=False):
            m = gsel[j] & vp[i]
            if s[i, j].sum() <= 0 or not m.any():
                continue
            matched.add(j)
            side = np.sign(xg[j, m] - 255.5)
            off = float(np.mean((xp[i, m] - xg[j, m]) * side / d[m]))
            ab = float(np.mean(np.abs(xp[i, m] - xg[j, m]) / d[m]))
            (a["centre"] if j == ci else a["side"]).append(off)
            (a["abs_c"] if j == ci else a["abs_s"]).append(ab)
        a["unmatched"].append(float(sum(gsel[j].sum() for j in range(len(gr)) if j not in matched) / max(1, gsel.sum())))
for method, a in acc.items():
    def f(x):
        return f"{np.mean(x):+.3f}" if x else "n/a"
    print(f"{prof}{' on real soil' if '--real-soil' in sys.argv else ''} {method}: CRDA {np.mean(a['crda']):.3f}; "
          f"centre row offset {f(a['centre'])} (|dx| {np.mean(a['abs_c']):.3f}, n {len(a['centre'])}); side rows offset "
          f"{f(a['side'])} (|dx| {np.mean(a['abs_s']):.3f}, n {len(a['side'])}) spacings; label points unmatched "
          f"{np.mean(a['unmatched']):.3f}")
