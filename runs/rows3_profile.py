"""Thread-CPU split of ``extract_rows`` by step on cached working masks (runs/prior_eval.py caches).

    python runs/rows3_profile.py /tmp/rows3/c-val.npz [--n 100] [--set rows.work_height=192 ...]

Each step function imported by ``edge.rows.extract`` is wrapped by a thread-CPU timer; "other" is the
inline code of ``extract_rows`` (binarize, candidate support, clustering, dilation).
"""

from __future__ import annotations

import argparse
import time
from collections import defaultdict
from pathlib import Path

import numpy as np
from steady_heap import steady_heap

import edge.rows.extract as ex
from edge.config import Config
from edge.pipeline import Pipeline

STEPS = ["_work_maps", "_run_centres", "_hough_directed", "_refine", "_make_rows", "_vanishing_point",
         "_fan_rows", "apply_prior"]


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("cache", type=Path)
    ap.add_argument("--n", type=int, default=100)
    ap.add_argument("--set", nargs="*", default=[])
    a = ap.parse_args()
    steady_heap()  # the pipeline's steady-state heap (runs/steady_heap.py): no page faults per mask
    acc: dict[str, float] = defaultdict(float)

    def wrap(name, f):
        def g(*args, **kw):
            c = time.thread_time()
            try:
                return f(*args, **kw)
            finally:
                acc[name] += time.thread_time() - c
        return g

    for s in STEPS:
        setattr(ex, s, wrap(s, getattr(ex, s)))
    cfg = Config()
    for kv in a.set:
        k, v = kv.split("=")
        sec, key = k.split(".")
        cur = getattr(getattr(cfg, sec), key)
        setattr(getattr(cfg, sec), key, v.lower() == "true" if isinstance(cur, bool) else type(cur)(v))
    pipe = Pipeline(cfg)
    z = np.load(a.cache)
    masks = [z["masks"][i].astype(np.float32) for i in range(min(a.n, len(z["masks"])))]
    s, fw = int(z["size"]), int(z["frame_w"])
    for m in masks[:5]:
        pipe.rows(m, (fw, s))
    acc.clear()
    tot, per = 0.0, []
    for m in masks:
        c = time.thread_time()
        pipe.rows(m, (fw, s))
        d = time.thread_time() - c
        tot += d
        per.append(d)
    n = len(masks)
    print(f"{a.cache.name} {' '.join(a.set) or 'default'}: {n} masks, total {1e3 * tot / n:.2f} ms/mask "
          f"(median {1e3 * np.median(per):.2f})")
    for k in STEPS:
        print(f"  {k:18s} {1e3 * acc[k] / n:6.2f}")
    print(f"  {'other':18s} {1e3 * (tot - sum(acc.values())) / n:6.2f}")


if __name__ == "__main__":
    main()
