"""Would warping each frame to the CRDLD camera's view (the mount known from the robot's config) fix the
suite's mount conditions? A check of the idea, not a runtime feature (docs/experiments.md, issue 15).

    python runs/view_normalise_eval.py --n 30 --conditions height-1.5m,pitch-15,pitch-50,height-0.4m

For each mount condition of ``export.conditions.CONDITIONS`` and the first ``n`` val images: the
condition's image scored as the suite scores it ("direct"), then the same image warped back to the
CRDLD camera by the inverse of the condition's ground-plane homography before the model, and

* ``mask``: the model's working mask warped forward again, rows found on it;
* ``rows``: rows found in the CRDLD view, their points mapped forward by the homography.

Metrics are ``lab.metrics``' at 512x512 against the condition's moved label, as ``edge-suite``.
"""

from __future__ import annotations

import argparse
import dataclasses
from pathlib import Path

import cv2
import numpy as np

from edge.config import Config
from export.conditions import CONDITIONS, mount_homography
from lab import metrics
from lab.evaluate import Evaluator, list_labelled
from lab.suite import SIZE, apply_condition, load_item


def _map_rows(rows, hmat):
    out = []
    for r in rows:
        p = np.column_stack([r.points, np.ones(len(r.points))]) @ hmat.T
        ok = p[:, 2] > 1e-9
        q = (p[ok, :2] / p[ok, 2:3]).astype(np.float32)
        if len(q) >= 2:
            out.append(dataclasses.replace(r, points=q))
    return out


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--data", type=Path, default=Path("../shared/crdld/val"))
    ap.add_argument("--n", type=int, default=30)
    ap.add_argument("--conditions", default="height-1.5m,pitch-15,pitch-50,height-0.4m")
    a = ap.parse_args()
    ev = Evaluator(Config(), ["tiles"], False, SIZE, None)
    pipe = ev.pipelines["tiles"]
    items = list_labelled(a.data)[: a.n]
    for name in a.conditions.split(","):
        cond = CONDITIONS[name]
        hs, _ = mount_homography(cond.mount, (SIZE, SIZE))
        per = {"direct": [], "mask": [], "rows": []}
        for i, (ip, lp) in enumerate(items):
            img, lab = apply_condition(cond, *load_item(ip, lp), i)
            gt = metrics.gt_rows_from_label(lab)
            scored = {}
            prob, rows, _ = ev.predict(img)["unet-tiles"]
            scored["direct"] = (prob, rows)
            canon = cv2.warpPerspective(img, np.linalg.inv(hs), (SIZE, SIZE), flags=cv2.INTER_LINEAR,
                                        borderMode=cv2.BORDER_REPLICATE)
            mc = pipe.mask(canon)
            wh, ww = mc.shape
            s = np.diag([ww / SIZE, wh / SIZE, 1.0])
            mb = cv2.warpPerspective(mc, s @ hs @ np.linalg.inv(s), (ww, wh), flags=cv2.INTER_LINEAR,
                                     borderMode=cv2.BORDER_CONSTANT, borderValue=0)
            pb = cv2.resize(mb, (SIZE, SIZE), interpolation=cv2.INTER_LINEAR)
            scored["mask"] = (pb, pipe.rows(mb, (SIZE, SIZE)))
            scored["rows"] = (pb, _map_rows(pipe.rows(mc, (SIZE, SIZE)), hs))
            for key, (p, r) in scored.items():
                per[key].append(metrics.image_metrics(p, lab, threshold=pipe.threshold, pred_rows=r, gt_rows=gt,
                                                      name=ip.name))
        cells = []
        for key, v in per.items():
            g = metrics.aggregate(v)
            cells.append(f"{key} CRDA {g['crda']:.3f} P {g['row_precision']:.3f} R {g['row_recall']:.3f}")
        print(f"{name:12s} " + " | ".join(cells), flush=True)


if __name__ == "__main__":
    main()
