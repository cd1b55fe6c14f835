"""Issue 15, twenty-sixth session: is val's centre angle (the issue's <= 1.0 deg) a tail of a few images?

Reads each candidate's per-image edge-eval output (``per_image.jsonl``, kept outside the repository by
runs/candidates/score.sh in /work/cand/NAME/eval-val-extra) and prints, over the images whose centre row was
hit, the mean, median and tail of the centre-angle error (degrees), the worst 5 %'s mean and share of the sum, and
the mean if those images had the median error.

    python runs/s26/centre_angle_tail.py gd4-s25 fggf-30n2048 gdx-50n2048 foldg2
"""

from __future__ import annotations

import argparse
import json
from pathlib import Path

import numpy as np


def centre_angles(path: Path) -> tuple[np.ndarray, list[str]]:
    """Centre-angle errors (deg) of the centre-row hits in one per_image.jsonl, sorted, and their images."""
    rows = [json.loads(line)["metrics"]["unet-tiles"] for line in path.read_text().splitlines() if line]
    hits = sorted((r["centre_angle_err_deg"], r["name"]) for r in rows
                  if r["centre_hit"] and r["centre_angle_err_deg"] is not None)
    return np.array([e for e, _ in hits]), [n for _, n in hits]


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("names", nargs="+", help="candidates under --root")
    ap.add_argument("--root", type=Path, default=Path("/work/cand"))
    args = ap.parse_args()
    print("candidate      hits  mean   median  p90   p95   max   worst 5 %: n  mean  share  mean with them at the median")
    worst = {}
    for name in args.names:
        a, images = centre_angles(args.root / name / "eval-val-extra" / "per_image.jsonl")
        k = max(1, int(0.05 * a.size))
        capped = np.concatenate([a[:-k], np.full(k, np.median(a))])
        print(f"{name:<14} {a.size:4d}  {a.mean():.3f}  {np.median(a):.3f}   {np.percentile(a, 90):.2f}  "
              f"{np.percentile(a, 95):.2f}  {a.max():.2f}  {k:12d}  {a[-k:].mean():.2f}  {a[-k:].sum() / a.sum():.2f}"
              f"   {capped.mean():.3f}")
        worst[name] = images[-k:][::-1]
    for name, images in worst.items():
        print(f"{name}: worst 5 %, worst first: {' '.join(images)}")


if __name__ == "__main__":
    main()
