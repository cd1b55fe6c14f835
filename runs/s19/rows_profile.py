"""Issue 19, nineteenth session: where the full row search's time goes on the key-frame fixtures.

    python runs/s19/rows_profile.py [--fixtures fixtures] [--rounds 3] [--cache /tmp/fx-masks.npz] [--top 30] [--steps]

Masks come from the shipped model once (cached); the search runs with tracking off (every frame
searched), timed per call, then once more under cProfile (sorted by own time). ``--steps``: instead of
cProfile, wall time per call of each step function (extract_rows' steps, the refit and fan helpers).
"""

from __future__ import annotations

import argparse
import collections
import cProfile
import pstats
import time
from pathlib import Path

import cv2
import numpy as np

from edge.config import Config
from edge.pipeline import Pipeline
from edge.source import Frame

STEPS = ("_work_maps", "_run_centres", "_hough_directed", "_refine", "_make_rows", "_vanishing_point", "_fan_rows",
         "apply_prior")


def _timed(f, name: str, acc: dict, calls: collections.Counter):
    """f, adding its wall time (s) to acc[name] and its calls to calls[name]."""
    def g(*args, **kw):
        t0 = time.perf_counter()
        try:
            return f(*args, **kw)
        finally:
            acc[name] += time.perf_counter() - t0
            calls[name] += 1
    return g


def masks_of(fixtures: Path, cache: Path) -> tuple[list[np.ndarray], list[tuple[int, int]]]:
    if cache.exists():
        z = np.load(cache)
        return [m for m in z["masks"]], [tuple(w) for w in z["wh"]]
    pipe = Pipeline(Config())
    ms, whs = [], []
    for i, f in enumerate(sorted((fixtures / "frames").glob("*.jpg"))):
        bgr = cv2.imread(str(f), cv2.IMREAD_COLOR)
        ms.append(pipe.front(Frame(seq=i, stamp_ns=0, bgr=bgr)).mask)
        whs.append(bgr.shape[1::-1])
    np.savez(cache, masks=np.stack(ms), wh=np.array(whs))
    return ms, whs


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--fixtures", type=Path, default=Path("fixtures"))
    ap.add_argument("--rounds", type=int, default=3)
    ap.add_argument("--cache", type=Path, default=Path("/tmp/fx-masks.npz"))
    ap.add_argument("--top", type=int, default=30)
    ap.add_argument("--steps", action="store_true")
    a = ap.parse_args()
    acc: dict[str, float] = collections.defaultdict(float)
    calls: collections.Counter[str] = collections.Counter()
    if a.steps:
        import edge.pipeline as pl
        import edge.rows.extract as ex
        import edge.rows.fan as fan
        import edge.rows.fit as fit
        for mod, names in ((ex, STEPS), (pl, ("strong_support", "to_frame")),
                           (fit, ("_assign", "_fit_models", "_merge_duplicates", "_absorb", "_samples")),
                           (fan, ("_refit_to_centres", "_line_row"))):
            for name in names:
                setattr(mod, name, _timed(getattr(mod, name), name, acc, calls))
    masks, whs = masks_of(a.fixtures, a.cache)
    cfg = Config()
    cfg.rows.track = False
    pipe = Pipeline(cfg)
    empty = np.empty((0, 0, 3), np.uint8)
    t = []
    for k in range(a.rounds):
        for i, (m, wh) in enumerate(zip(masks, whs, strict=True)):
            fr = Frame(seq=k * len(masks) + i, stamp_ns=0, bgr=empty)
            t0 = time.perf_counter()
            pipe.rows(m, wh, fr)
            t.append((time.perf_counter() - t0) * 1e3)
    print(f"{len(masks)} masks x {a.rounds}: full search p50 {np.median(t):.2f} ms, mean {np.mean(t):.2f}")
    if a.steps:
        n = len(t)
        for name, v in sorted(acc.items(), key=lambda kv: -kv[1]):
            print(f"  {name:18s} {1e3 * v / n:6.2f} ms a mask, {calls[name] / n:4.1f} calls")
        return
    pr = cProfile.Profile()
    pr.enable()
    for i, (m, wh) in enumerate(zip(masks, whs, strict=True)):
        pipe.rows(m, wh, Frame(seq=10_000 + i, stamp_ns=0, bgr=empty))
    pr.disable()
    st = pstats.Stats(pr)
    print(f"calls per mask: {st.total_calls / len(masks):.0f}")
    st.sort_stats("tottime").print_stats(a.top)


if __name__ == "__main__":
    main()
