"""Experiment (issue 15, curved fields): skip the vanishing-point fan when the fitted rows bend one way
together (a curved field, where a fan of straight lines through one point straightens the rows), scored on
cached masks (``runs/prior_eval.py cache``).

    python runs/bend_gate_eval.py [--sag 3.0] [--min-rows 3] [--agree 1.0] CACHE.npz ...

Each fitted row's bend is the sagitta of a quadratic x(u) fitted to its centre points (working px; +: the
middle of the row lies to the right of its chord); the field counts as curved when at least ``--min-rows``
rows bend by ``--sag`` px or more and ``--agree`` of those share one sign.
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent))
import edge.rows.extract as ex  # noqa: E402
from edge.rows.fit import _assign  # noqa: E402
from prior_eval import metrics_line, score  # noqa: E402

A = argparse.Namespace(sag=3.0, min_rows=3, agree=1.0)
STATE = {"m": None, "pts": None, "grid": None, "gated": 0}
_refine, _vp = ex._refine, ex._vanishing_point


def _keep_refine(pts, init, tol, cfg, grid):
    m = _refine(pts, init, tol, cfg, grid)
    STATE.update(m=m, pts=pts, grid=grid)
    return m


def _bends(cfg) -> np.ndarray:
    m, pts, grid = STATE["m"], STATE["pts"], STATE["grid"]
    hw = grid.hw
    owner, amb, _ = _assign(pts.px, pts.pu, m, max(1.0, cfg.fit_tol_frac * hw), hw, pts.slope, cfg.dir_tol_deg)
    out = []
    for k in range(len(m)):
        sel = (owner == k) & ~amb
        if sel.sum() < 16:
            continue
        u, x = pts.pu[sel], pts.px[sel]
        span = float(u.max() - u.min())
        if span < 0.3:
            continue
        c2 = np.polyfit(u, x, 2)[0]
        out.append(c2 * span * span / 4.0)
    return np.array(out)


def _gated_vp(rows, cfg, h):
    b = _bends(cfg)
    big = b[np.abs(b) >= A.sag]
    if big.size >= A.min_rows and max((big > 0).mean(), (big < 0).mean()) >= A.agree:
        STATE["gated"] += 1
        return None
    return _vp(rows, cfg, h)


def main() -> int:
    ap = argparse.ArgumentParser()
    ap.add_argument("caches", type=Path, nargs="+")
    ap.add_argument("--sag", type=float, default=3.0)
    ap.add_argument("--min-rows", type=int, default=3)
    ap.add_argument("--agree", type=float, default=1.0)
    ap.add_argument("-v", action="store_true")
    a = ap.parse_args()
    A.sag, A.min_rows, A.agree = a.sag, a.min_rows, a.agree
    ex._refine, ex._vanishing_point = _keep_refine, _gated_vp
    for p in a.caches:
        STATE["gated"] = 0
        g = score(p, [], verbose=a.v, quiet=not a.v)
        print(f"{p.stem:8s} sag {a.sag} min_rows {a.min_rows} agree {a.agree}: {metrics_line(g)}  "
              f"gated {STATE['gated']}", flush=True)
    return 0


if __name__ == "__main__":
    sys.exit(main())
