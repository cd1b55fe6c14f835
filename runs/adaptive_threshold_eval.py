"""A per-frame mask threshold that follows the mask's own confidence, scored on cached masks (issue 15; measured, not taken).

    python runs/prior_eval.py cache ../shared/crdld/val /tmp/c-val.npz [--condition greyscale]
    python runs/adaptive_threshold_eval.py REF FLOOR /tmp/c-val.npz /tmp/c-greyscale.npz ...

For each cached working mask the pipeline's threshold (the model card's) is scaled by
clip(p99(mask) / REF, FLOOR, 1) before ``Pipeline.rows`` (REF <= 0: unscaled); scoring as
``runs/prior_eval.py score`` (the probability metrics at the card's threshold). Prints the median p99
of each cache and one line of CRDA, row P/R and centre hit per cache. docs/experiments.md has the results.
"""

from __future__ import annotations

import sys

import cv2
import numpy as np

from edge.config import Config
from edge.pipeline import Pipeline
from lab import metrics


def main(argv: list[str]) -> int:
    if len(argv) < 3:
        print(__doc__.strip().splitlines()[0], file=sys.stderr)
        return 2
    ref, floor = float(argv[0]), float(argv[1])
    for path in argv[2:]:
        z = np.load(path)
        pipe = Pipeline(Config())
        base = pipe.threshold
        s, fw = int(z["size"]), int(z["frame_w"])
        res, p99s = [], []
        for i in range(len(z["masks"])):
            m = z["masks"][i].astype(np.float32)
            gt = np.unpackbits(z["gts"][i])[: s * s].reshape(s, s)
            p99s.append(float(np.percentile(m, 99)))
            pipe.threshold = base * (1.0 if ref <= 0 else float(np.clip(p99s[-1] / ref, floor, 1.0)))
            rows = [] if z["no_rows"][i] else pipe.rows(m, (fw, s))
            rows = [r.scaled(s / fw, 1.0) for r in rows]
            res.append(metrics.image_metrics(cv2.resize(m, (s, s)), gt, threshold=base, pred_rows=rows,
                                             gt_rows=metrics.gt_rows_from_label(gt), name=str(z["names"][i])))
        a = metrics.aggregate(res)
        print(f"{path}: median p99 {np.median(p99s):.3f}; ref {ref} floor {floor}: CRDA {a['crda']:.3f} "
              f"P {a['row_precision']:.3f} R {a['row_recall']:.3f} hit {a['centre_hit_rate']:.3f}", flush=True)
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
