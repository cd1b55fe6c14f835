"""Issue 19, seventeenth session: what the row stage costs on the key-frame fixtures (``fixtures/frames``,
every frame another scene) with tracking on (a follow is tried, fails, then the full search) and off
(the full search alone), the two interleaved call by call on the same cached masks.

    python runs/s17/rows_split.py [--fixtures fixtures] [--rounds 5]
"""

from __future__ import annotations

import argparse
import collections
import json
import time
from pathlib import Path

import cv2
import numpy as np

from edge.config import Config
from edge.pipeline import Pipeline
from edge.source import Frame


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--fixtures", type=Path, default=Path("fixtures"))
    ap.add_argument("--rounds", type=int, default=5)
    a = ap.parse_args()
    files = sorted((a.fixtures / "frames").glob("*.jpg"))
    on = Pipeline(Config())
    cfg = Config()
    cfg.rows.track = False
    off = Pipeline(cfg)
    masks = []
    for i, f in enumerate(files):
        bgr = cv2.imread(str(f), cv2.IMREAD_COLOR)
        masks.append((on.front(Frame(seq=i, stamp_ns=0, bgr=bgr)).mask, bgr.shape[1::-1]))
    t: dict[str, list[float]] = collections.defaultdict(list)
    seq = 0
    empty = np.empty((0, 0, 3), np.uint8)
    for _ in range(a.rounds):
        for m, wh in masks:
            fr = Frame(seq=seq, stamp_ns=seq * 33_333_333, bgr=empty)
            t0 = time.perf_counter()
            on.rows(m, wh, fr)
            t1 = time.perf_counter()
            off.rows(m, wh, fr)
            t2 = time.perf_counter()
            t[f"on:{on.rows_source}:{on.track_miss}"].append((t1 - t0) * 1e3)
            t["off:search"].append((t2 - t1) * 1e3)
            seq += 1
    print(json.dumps({k: {"n": len(v), "p50_ms": round(float(np.median(v)), 2),
                          "mean_ms": round(float(np.mean(v)), 2)} for k, v in sorted(t.items())}, indent=1))


if __name__ == "__main__":
    main()
