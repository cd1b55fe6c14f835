"""Issue 19: where ``Pipeline.rows`` spends its time on a camera-rate replay, followed vs searched.

The masks of every frame of FIXTURES (default ``fixtures/stream``, ``edge-fixtures --stream``) are made
once (the model's front half); the row stage then runs over them in order ``--rounds`` times, every
call timed by ``time.perf_counter`` and split by ``Pipeline.rows_source``; ``--profile`` adds a
cProfile table of the followed calls.

    python runs/track/profile_rows.py [--fixtures fixtures/stream] [--rounds 5] [--profile]
"""

from __future__ import annotations

import argparse
import cProfile
import json
import pstats
import time
from pathlib import Path

import cv2
import numpy as np

from edge.config import Config
from edge.pipeline import Pipeline
from edge.source import Frame


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--fixtures", type=Path, default=Path("fixtures/stream"))
    ap.add_argument("--rounds", type=int, default=5)
    ap.add_argument("--profile", action="store_true")
    a = ap.parse_args()
    files = sorted((a.fixtures / "frames").glob("*.jpg"))
    pipe = Pipeline(Config())
    masks = []
    for i, f in enumerate(files):
        bgr = cv2.imread(str(f), cv2.IMREAD_COLOR)
        masks.append((pipe.front(Frame(seq=i, stamp_ns=0, bgr=bgr)).mask, bgr.shape[1::-1]))
    times: dict[str, list[float]] = {"track": [], "search": []}
    prof = cProfile.Profile() if a.profile else None
    seq = 0
    for _ in range(a.rounds):
        for m, wh in masks:
            fr = Frame(seq=seq, stamp_ns=seq * 66_666_667, bgr=np.empty((0, 0, 3), np.uint8))
            t0 = time.perf_counter()
            if prof is not None:
                prof.enable()
            pipe.rows(m, wh, fr)
            if prof is not None:
                prof.disable()
            times[pipe.rows_source].append((time.perf_counter() - t0) * 1e3)
            seq += 1
    print(json.dumps({k: {"n": len(v), "p50_ms": float(np.median(v)) if v else None,
                          "mean_ms": float(np.mean(v)) if v else None} for k, v in times.items()}))
    if prof is not None:
        pstats.Stats(prof).sort_stats("tottime").print_stats(18)


if __name__ == "__main__":
    main()
