"""Output ensembles of candidate models, scored by the row stage on cached masks (issue 15: is an
average of several models' probability masks a better teacher than any one of them?).

    python runs/prior_eval.py cache DATA_DIR OUT.npz --model MODEL.onnx      # one model's masks, per member
    python runs/ens_eval.py A.npz B.npz ... [--weights 1 1 ...] [--threshold T]

The members' masks are averaged (weights, default equal) and the row stage is scored on the average at
threshold T (default: the first member's model-card threshold, stored in its cache) with
``runs/prior_eval.score``; each member alone is scored first, at its own threshold.
"""

from __future__ import annotations

import argparse
import sys
import tempfile
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent))
from prior_eval import metrics_line, score  # noqa: E402


def _line(path: Path, thr: float) -> str:
    return metrics_line(score(path, [f"model.threshold={thr}"], quiet=True))


def main() -> int:
    ap = argparse.ArgumentParser()
    ap.add_argument("caches", type=Path, nargs="+")
    ap.add_argument("--weights", type=float, nargs="*")
    ap.add_argument("--threshold", type=float)
    a = ap.parse_args()
    zs = [dict(np.load(p)) for p in a.caches]
    if a.weights and len(a.weights) != len(zs):
        raise SystemExit(f"ens_eval: {len(a.weights)} weights for {len(zs)} caches")
    w = np.asarray(a.weights or [1.0] * len(zs), np.float64)
    w = w / w.sum()
    thr = a.threshold if a.threshold is not None else float(zs[0]["threshold"])
    for p, z in zip(a.caches, zs, strict=True):
        print(f"{p.stem:14s} t={float(z['threshold']):.2f} {_line(p, float(z['threshold']))}", flush=True)
    ens = dict(zs[0], masks=sum(wk * z["masks"].astype(np.float32) for wk, z in zip(w, zs, strict=True)).astype(np.float16))
    with tempfile.TemporaryDirectory() as td:
        tmp = Path(td) / "ensemble.npz"
        np.savez(tmp, **ens)  # score reads a cache file
        members = " + ".join(f"{x:.2f} {p.stem}" for x, p in zip(w, a.caches, strict=True))
        print(f"{'ensemble':14s} t={thr:.2f} {_line(tmp, thr)}  ({members})")
    return 0


if __name__ == "__main__":
    sys.exit(main())
