"""Issue 15: where CRDA is lost under one suite condition (``runs/crda_breakdown.py``'s split, on the
suite's own images and labels), and how far the warped labels themselves are from one vanishing point.

    python runs/s16/condition_breakdown.py CONDITION [--limit 40] [--labels-only]
                                                  (CONDITION: clean or a suite name; --limit 0: all)

The first LIMIT val images go through ``lab.suite.apply_condition`` (image and label moved together for
the mount conditions) and the shipped pipeline as ``edge-suite`` runs it (16:9 restored, tiles). The
ground-truth points CRDA scores (the lower image half) are split into: no predicted row assigned,
beyond the assigned row's extent, farther than 0.1 spacing, and the rest (mean CRDA score of those).
The labels' own ceiling: each image's straight label rows (3 or more) refitted through their common
vanishing point (``lab.metrics.label_limit_crda``), scored against the labels; on flat ground straight rows
are parallel, so a detector that draws the true rows meets at one point too, and label noise that
is small against the spacing of the clean view can be large against the spacing of a moved camera.
``--labels-only`` skips the model (the ceiling alone).
"""
from __future__ import annotations

import argparse
import sys
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parents[2]))
sys.path.insert(0, str(Path(__file__).resolve().parents[1]))
from crda_breakdown import split_loss  # noqa: E402

from edge.config import load_config  # noqa: E402
from export.conditions import CONDITIONS  # noqa: E402
from lab import metrics  # noqa: E402
from lab.evaluate import Evaluator, list_labelled  # noqa: E402
from lab.suite import apply_condition, load_item  # noqa: E402


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("condition")
    ap.add_argument("--data", type=Path, default=Path("../shared/crdld/val"))
    ap.add_argument("--limit", type=int, default=40)
    ap.add_argument("--labels-only", action="store_true")
    a = ap.parse_args()
    ev = Evaluator(load_config(None), ["tiles"], False, 512, 16 / 9)
    crdas, lost, zs, n_gt, n_pred, vp_crda = [], np.zeros(3), [], [], [], []
    for k, item in enumerate(list_labelled(a.data)[:a.limit or None]):
        got = load_item(item[0], item[1])
        if got is None:
            continue
        bgr, lab = got
        if a.condition != "clean":
            bgr, lab = apply_condition(CONDITIONS[a.condition], bgr, lab, k)
        gr = metrics.gt_rows_from_label(lab)
        c = metrics.label_limit_crda(gr, 512, 512)
        if c is not None:
            vp_crda.append(c)
        if a.labels_only:
            continue
        _, rows, _ = ev.predict(bgr)["unet-tiles"]
        rs = metrics.row_scores(rows, gr, 512, 512)
        if rs.crda is None:
            continue
        crdas.append(rs.crda)
        n_gt.append(len(gr))
        n_pred.append(len(rows))
        split_loss(gr, rows, lost, zs)
    if a.labels_only:
        print(f"{a.condition}: the labels refitted through one vanishing point score CRDA {np.mean(vp_crda):.3f} "
              f"({len(vp_crda)} images)")
        return
    z = np.concatenate(zs)
    n = len(crdas)
    print(f"{a.condition}: {n} images, CRDA {np.mean(crdas):.3f}; label rows per image {np.mean(n_gt):.2f}, "
          f"predicted {np.mean(n_pred):.2f}")
    print(f"  share of scored label points lost: no row assigned {lost[0] / n:.3f}, beyond the row's extent "
          f"{lost[1] / n:.3f}, farther than 0.1 spacing {lost[2] / n:.3f}; the rest score "
          f"{np.mean(np.maximum(0, 1 - (z / metrics.SIGMA_CRDA) ** 2)):.3f} on average")
    print(f"  the labels refitted through one vanishing point score CRDA {np.mean(vp_crda):.3f} "
          f"({len(vp_crda)} images)")


if __name__ == "__main__":
    main()
