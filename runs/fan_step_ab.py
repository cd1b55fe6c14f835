"""``rows.fan_step_px`` 2 vs 4, interleaved mask by mask in one process (issue 19): row-stage thread CPU.

    python runs/fan_step_ab.py /work/tmp/c/c-fix.npz /work/tmp/c/c-val.npz [--rounds 3]

Caches of working masks as ``runs/prior_eval.py cache`` makes them. For every mask, extract_rows at
the pipeline's threshold with step 2 then step 4 (the order flipped each round); prints the median
thread CPU per mask of each and their ratio, and how many masks give a different row count.
"""

from __future__ import annotations

import argparse
import time
from pathlib import Path

import numpy as np

from edge.config import Config
from edge.pipeline import Pipeline
from edge.rows import extract_rows


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("caches", type=Path, nargs="+")
    ap.add_argument("--rounds", type=int, default=3)
    a = ap.parse_args()
    base = Config()
    thr = Pipeline(base).rows_threshold  # the model card's threshold x rows.threshold_share, as the pipeline
    cfgs = {s: base.rows.model_copy(update={"fan_step_px": float(s)}) for s in (2, 4)}
    for cache in a.caches:
        masks = [m.astype(np.float32) for m in np.load(cache, allow_pickle=True)["masks"]]
        t = {2: [], 4: []}
        differ = 0
        for r in range(a.rounds):
            for m in masks:
                counts = {}
                for s in ((2, 4) if r % 2 == 0 else (4, 2)):
                    c0 = time.thread_time()
                    counts[s] = len(extract_rows(m, cfgs[s], threshold=thr))
                    t[s].append(time.thread_time() - c0)
                differ += r == 0 and counts[2] != counts[4]
        m2, m4 = np.median(t[2]) * 1e3, np.median(t[4]) * 1e3
        print(f"{cache.name}: {len(masks)} masks x {a.rounds} rounds: step 2 {m2:.2f} ms, step 4 {m4:.2f} ms "
              f"(x{m4 / m2:.3f}, {m2 - m4:+.2f} ms saved); masks with another row count: {differ}")


if __name__ == "__main__":
    main()
