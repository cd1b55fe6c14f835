"""Where CRDA is lost on a labelled folder: a one-off analysis behind the README's Accuracy notes.

    python runs/crda_breakdown.py ../shared/crdld/val [--model M.onnx]

Runs the shipped pipeline (tiles, as edge-eval) and splits the ground-truth points of the lower
image half (what CRDA scores) into: rows with no predicted row assigned, points beyond the assigned
row's extent, points farther than 0.1 spacing (score 0), and the rest, whose |dx| / spacing is
summarised. Then checks how exact the hand-drawn labels are: the straight label rows of each image
(3 or more) are refitted through their common vanishing point (least squares, each row keeping its
slope), and the shift that costs them at y = 400 (of 512) and their CRDA against the labels are
reported. Prints one block of text.
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

import cv2
import numpy as np
from scipy.optimize import linear_sum_assignment

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))
from edge.config import load_config  # noqa: E402
from export.data import list_labelled  # noqa: E402
from lab import metrics  # noqa: E402
from lab.evaluate import Evaluator  # noqa: E402


def split_loss(gr: list, rows: list, lost: np.ndarray, zs: list) -> None:
    """Add one image's split to ``lost`` (shares of its scored label points: no row assigned, beyond the
    assigned row's extent, farther than 0.1 spacing) and its scored points' |dx| / spacing to ``zs``
    (the lower half, 512 px frame, CRDA's assignment)."""
    v = np.arange(256, 512, dtype=float)
    xg, vg = metrics._row_samples(gr, v, 512)
    xp, vp = metrics._row_samples(rows, v, 512)
    d = metrics._spacing(xg)
    gsel = vg & np.isfinite(d)[None]
    tot = max(1, gsel.sum())
    if not xp.shape[0]:
        lost[0] += 1.0
        return
    z = (xp[:, None] - xg[None]) / (metrics.SIGMA_CRDA * np.where(np.isfinite(d), d, 1))[None, None]
    s = np.maximum(0, 1 - z * z) * (gsel[None] & vp[:, None])
    r, c = linear_sum_assignment(-s.sum(2))
    unassigned = np.ones(len(gr), bool)
    unassigned[c] = False
    lost[0] += gsel[unassigned].sum() / tot
    for i, j in zip(r, c, strict=True):
        lost[1] += (gsel[j] & ~vp[i]).sum() / tot
        lost[2] += (gsel[j] & vp[i] & (np.abs(z[i, j]) >= 1)).sum() / tot
        m = gsel[j] & vp[i] & (np.abs(z[i, j]) < 1)
        zs.append(z[i, j][m] * metrics.SIGMA_CRDA)


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("data", type=Path)
    ap.add_argument("--model", type=Path)
    a = ap.parse_args()
    cfg = load_config(None, overrides={"model": {"path": str(a.model)}} if a.model else None)
    ev = Evaluator(cfg, ["tiles"], False, 512, 16 / 9)
    crdas, lost, zs = [], np.zeros(3), []
    vp_shift, vp_crda = [], []
    for ip, lp in list_labelled(a.data):
        bgr = cv2.resize(cv2.imread(str(ip)), (512, 512), interpolation=cv2.INTER_AREA)
        gt = (cv2.resize(cv2.imread(str(lp), 0), (512, 512), interpolation=cv2.INTER_LINEAR) > 127).astype(np.uint8)
        gr = metrics.gt_rows_from_label(gt)
        vp_rows = metrics.rows_through_one_point(gr, 512, 512)
        if vp_rows is not None:
            vp_crda.append(metrics.row_scores(vp_rows, gr, 512, 512).crda)
            if len(vp_rows) == len(gr):  # (a refitted row that leaves the image is not compared)
                vp_shift.append(float(np.median([abs(float(a.x_at(400.0)) - float(b.x_at(400.0)))
                                                 for a, b in zip(gr, vp_rows, strict=True)])))
        _, rows, _ = ev.predict(bgr)["unet-tiles"]
        rs = metrics.row_scores(rows, gr, 512, 512)
        if rs.crda is None:
            continue
        crdas.append(rs.crda)
        split_loss(gr, rows, lost, zs)
    z = np.concatenate(zs)
    n = len(crdas)
    print(f"{a.data}: {n} images, CRDA {np.mean(crdas):.3f}")
    print(f"share of ground-truth points lost: no row assigned {lost[0] / n:.3f}, beyond the predicted row's extent "
          f"{lost[1] / n:.3f}, farther than 0.1 spacing {lost[2] / n:.3f}")
    print(f"scored points: |dx|/spacing median {np.median(np.abs(z)):.4f}, mean {np.abs(z).mean():.4f}, p90 "
          f"{np.percentile(np.abs(z), 90):.4f}; signed mean {z.mean():+.4f}; mean CRDA score "
          f"{np.mean(np.maximum(0, 1 - (z / metrics.SIGMA_CRDA) ** 2)):.3f}")
    sh = np.array(vp_shift)
    print(f"labels through one vanishing point ({len(vp_crda)} images with 3+ straight label rows): median row shift at "
          f"y = 400 {np.median(sh):.1f} px (per-image medians), CRDA against the labels "
          f"{np.mean([c for c in vp_crda if c is not None]):.3f}")


if __name__ == "__main__":
    main()
