"""Where the row mask sits across a row, by the row's place in the image: a one-off analysis (issue 15).

    python runs/prior_eval.py cache ../shared/crdld/val /tmp/c-val.npz            # the model's masks
    python runs/prior_eval.py cache ../shared/crdld/val /tmp/e-val.npz --exg      # excess-green vegetation
    python runs/prior_eval.py cache ../shared/crdld/val /tmp/o-val.npz --oracle   # the label itself
    python runs/mask_offset_eval.py /tmp/c-val.npz /tmp/e-val.npz /tmp/o-val.npz

For every label row (``lab.metrics.gt_rows_from_label``) at every 8th image row of the lower half
(what CRDA scores), the centre of the mask's profile across the row (the part above half its peak,
within 0.3 spacing of the label) is compared with the label's x. Offsets are in the 512 x 512 label
frame, px, and in units of 0.1 x the local row spacing (CRDA's tolerance: an offset of 1 scores 0),
grouped by the row's distance from the image centre in spacings (- = left). Prints one table per cache.
"""

from __future__ import annotations

import argparse
from pathlib import Path

import numpy as np

from lab import metrics

GROUPS = [(-9.0, -1.5), (-1.5, -0.5), (-0.5, 0.5), (0.5, 1.5), (1.5, 9.0)]


def offsets(path: Path) -> np.ndarray:
    """(N, 3): row place (x - centre) / spacing, offset / (0.1 spacing), offset px (label frame)."""
    z = np.load(path)
    s = int(z["size"])
    H, W = z["masks"].shape[1:3]
    out = []
    for i in range(len(z["masks"])):
        m = z["masks"][i].astype(np.float32)
        g = metrics.gt_rows_from_label(np.unpackbits(z["gts"][i])[: s * s].reshape(s, s))
        if len(g) < 2:
            continue
        v = np.arange(s // 2, s, 8, dtype=float)
        xg, vg = metrics._row_samples(g, v, s)
        d = metrics._spacing(xg)
        for b, j in zip(*np.nonzero(vg & np.isfinite(d)[None, :]), strict=True):
            xm, ym = (xg[b, j] + 0.5) * W / s - 0.5, (v[j] + 0.5) * H / s - 0.5  # label frame -> mask grid
            half = 0.3 * d[j] * W / s
            lo, hi = int(max(0, np.floor(xm - half))), int(min(W - 1, np.ceil(xm + half)))
            prof = m[int(round(ym)), lo:hi + 1]
            if prof.size < 3 or prof.max() < 0.3:
                continue
            w = np.clip(prof - 0.5 * prof.max(), 0, None)
            dx = (lo + float((w * np.arange(prof.size)).sum() / w.sum()) - xm) * s / W
            out.append(((xg[b, j] - (s - 1) / 2) / d[j], dx / (0.1 * d[j]), dx))
    return np.array(out)


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("caches", nargs="+", type=Path, help="npz files of runs/prior_eval.py cache")
    args = ap.parse_args()
    for path in args.caches:
        r = offsets(path)
        print(f"{path.name}: {len(r)} samples")
        print("  row place (spacings)   n      offset (0.1 spacing) mean / median   offset px mean")
        for lo, hi in GROUPS:
            k = (r[:, 0] >= lo) & (r[:, 0] < hi)
            print(f"  [{lo:+.1f}, {hi:+.1f})  {k.sum():6d}   {r[k, 1].mean():+.3f} / {np.median(r[k, 1]):+.3f}"
                  f"            {r[k, 2].mean():+.2f}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
