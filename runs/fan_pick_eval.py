"""Experiment (issue 15): after the fan, keep a fitted row instead of the fan row it matches when the
fitted line has more mask strength along it (per-row choice), scored on cached masks.

    python runs/fan_pick_eval.py [--margin 0.0] [--match 0.5] CACHE.npz ...
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent))
import edge.rows.extract as ex  # noqa: E402
from prior_eval import metrics_line, score  # noqa: E402

_orig = ex._fan_rows
ARGS = argparse.Namespace(margin=0.0, match=0.5, lower=0.5)
STATS = {"fan": 0, "swapped": 0}


def _strength_along(r, strength, ys):
    hw, ww = strength.shape
    xs = r.x_at(ys)
    ok = (xs >= 0) & (xs <= ww - 1)
    if ok.sum() < 8:
        return -1.0
    xi = np.rint(xs[ok]).astype(np.intp)
    return float(strength[ys[ok].astype(np.intp), xi].mean())


def _patched(strength, near_mask, vp, cfg, threshold, grid, pts, fitted):
    fan = _orig(strength, near_mask, vp, cfg, threshold, grid, pts, fitted)
    if not fan:
        return fan
    STATS["fan"] += 1
    hw, ww = grid.hw, grid.ww
    ys = np.arange(int(ARGS.lower * hw), hw, 2.0)
    tol = ARGS.match * cfg.fan_min_sep_frac * ww
    out, used = [], set()
    for f in fan:
        xf = f.x_at(ys)
        best, bd = None, np.inf
        for j, g in enumerate(fitted):
            if j in used:
                continue
            d = float(np.nanmean(np.abs(g.x_at(ys) - xf)))
            if d < bd:
                best, bd = j, d
        if best is not None and bd < tol:
            g = fitted[best]
            if _strength_along(g, strength, ys) > (1.0 + ARGS.margin) * _strength_along(f, strength, ys):
                used.add(best)
                out.append(g)
                STATS["swapped"] += 1
                continue
        out.append(f)
    return out


def main() -> int:
    ap = argparse.ArgumentParser()
    ap.add_argument("caches", type=Path, nargs="+")
    ap.add_argument("--margin", type=float, default=0.0)
    ap.add_argument("--match", type=float, default=0.5)
    ap.add_argument("--lower", type=float, default=0.5)
    ap.add_argument("--off", action="store_true")
    a = ap.parse_args()
    ARGS.margin, ARGS.match, ARGS.lower = a.margin, a.match, a.lower
    if not a.off:
        ex._fan_rows = _patched
    for p in a.caches:
        STATS.update(fan=0, swapped=0)
        g = score(p, [], quiet=True)
        print(f"{p.stem:8s} margin {a.margin} match {a.match} lower {a.lower} off {a.off}: {metrics_line(g)}  "
              f"fans {STATS['fan']} swapped {STATS['swapped']}", flush=True)
    return 0


if __name__ == "__main__":
    sys.exit(main())
