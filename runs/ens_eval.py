"""Output ensembles of candidate models, scored by the row stage on cached masks (issue 15: is an
average of several models' probability masks a better teacher than any one of them?).

    python runs/ens_eval.py cache MODEL.onnx DATA_DIR OUT.npz [--condition NAME]   # one model's masks
    python runs/ens_eval.py score A.npz B.npz ... [--weights 1 1 ...] [--threshold T]

``score`` averages the members' masks (weights, default equal) and scores the row stage on the
average at threshold T (default: the first member's model-card threshold, stored in its cache),
with ``runs/prior_eval.score``; each member alone is scored first.
"""

from __future__ import annotations

import argparse
import contextlib
import io
import json
import sys
import tempfile
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent))
import prior_eval  # noqa: E402

from edge.config import Config  # noqa: E402


def _cache(model: Path, data_dir: Path, out: Path, condition: str | None) -> None:
    def cfg_for_model() -> Config:
        c = Config()
        c.model.path = model
        return c
    prior_eval.Config = cfg_for_model  # the cache's pipeline runs this model
    prior_eval.cache(data_dir, out, None, condition=condition)
    card = json.loads((model.parent / "model_card.json").read_text())
    z = dict(np.load(out))
    z["threshold"] = float(card["threshold"])
    np.savez_compressed(out, **z)


def _score(caches: list[Path], weights: list[float] | None, threshold: float | None) -> None:
    zs = [dict(np.load(p)) for p in caches]
    if weights and len(weights) != len(zs):
        raise SystemExit(f"ens_eval: {len(weights)} weights for {len(zs)} caches")
    w = np.asarray(weights or [1.0] * len(zs), np.float64)
    w = w / w.sum()
    thr = threshold if threshold is not None else float(zs[0]["threshold"])
    avg = sum(wk * z["masks"].astype(np.float32) for wk, z in zip(w, zs, strict=True))
    ens = dict(zs[0])
    ens["masks"] = avg.astype(np.float16)
    for p, z in zip(caches, zs, strict=True):
        print(f"{p.stem:14s} t={float(z['threshold']):.2f} {_line(p, float(z['threshold']))}", flush=True)
    with tempfile.TemporaryDirectory() as td:
        tmp = Path(td) / "ensemble.npz"
        np.savez(tmp, **ens)
        members = " + ".join(f"{x:.2f} {p.stem}" for x, p in zip(w, caches, strict=True))
        print(f"{'ensemble':14s} t={thr:.2f} {_line(tmp, thr)}  ({members})")


def _line(path: Path, thr: float) -> str:
    def cfg_at() -> Config:
        c = Config()
        c.model.threshold = thr
        return c
    prior_eval.Config = cfg_at
    with contextlib.redirect_stdout(io.StringIO()):
        g = prior_eval.score(path, [])
    return prior_eval.metrics_line(g)


def main() -> int:
    ap = argparse.ArgumentParser()
    sub = ap.add_subparsers(dest="cmd", required=True)
    c = sub.add_parser("cache")
    c.add_argument("model", type=Path)
    c.add_argument("data_dir", type=Path)
    c.add_argument("out", type=Path)
    c.add_argument("--condition")
    s = sub.add_parser("score")
    s.add_argument("caches", type=Path, nargs="+")
    s.add_argument("--weights", type=float, nargs="*")
    s.add_argument("--threshold", type=float)
    a = ap.parse_args()
    if a.cmd == "cache":
        _cache(a.model, a.data_dir, a.out, a.condition)
    else:
        _score(a.caches, a.weights, a.threshold)
    return 0


if __name__ == "__main__":
    sys.exit(main())
