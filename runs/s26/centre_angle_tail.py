"""Issue 15, twenty-sixth session: is val's centre angle (the issue's <= 1.0 deg) a tail of a few images?

Reads each candidate's per-image edge-eval output (``per_image.jsonl``, kept outside the repository by
runs/candidates/score.sh in /work/cand/NAME/eval-val-extra) and prints, over the images whose centre row was
hit, the mean, median and tail of the centre-angle error (degrees) and the share of the sum in the worst 5 %.

    python runs/s26/centre_angle_tail.py gd4-s25 fggf-30n2048 gdx-50n2048 foldg2
"""

from __future__ import annotations

import argparse
import json
from pathlib import Path

import numpy as np


def centre_angles(path: Path) -> np.ndarray:
    """Sorted centre-angle errors (deg) of the centre-row hits in one per_image.jsonl."""
    rows = [json.loads(line)["metrics"]["unet-tiles"] for line in path.read_text().splitlines() if line]
    return np.sort([r["centre_angle_err_deg"] for r in rows
                    if r["centre_hit"] and r["centre_angle_err_deg"] is not None])


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("names", nargs="+", help="candidates under --root")
    ap.add_argument("--root", type=Path, default=Path("/work/cand"))
    args = ap.parse_args()
    print("candidate      hits  mean  median  p90   p95   max   mean without worst 5 %  worst 5 % share")
    for name in args.names:
        a = centre_angles(args.root / name / "eval-val-extra" / "per_image.jsonl")
        k = max(1, int(0.05 * a.size))
        print(f"{name:<14} {a.size:4d}  {a.mean():.3f} {np.median(a):.3f}   {np.percentile(a, 90):.2f}  "
              f"{np.percentile(a, 95):.2f}  {a.max():.2f}  {a[:-k].mean():.3f}                   {a[-k:].sum() / a.sum():.2f}")


if __name__ == "__main__":
    main()
