"""Issue 19, seventeenth session: does the row search cost more right after the model ran? On the
key-frame fixtures, per frame, one pipeline (tracking off, so every call is the full search) times
``rows`` (a) right after ``front`` (tiles, inference, stitching) of that frame, (b) at once again on
the same mask, (c) again after a 30 ms sleep.

    python runs/s17/rows_after_infer.py [--fixtures fixtures] [--rounds 3]
"""

from __future__ import annotations

import argparse
import collections
import json
import resource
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
    ap.add_argument("--rounds", type=int, default=3)
    a = ap.parse_args()
    cfg = Config()
    cfg.rows.track = False
    pipe = Pipeline(cfg)
    frames = [cv2.imread(str(f), cv2.IMREAD_COLOR) for f in sorted((a.fixtures / "frames").glob("*.jpg"))]
    t: dict[str, list[float]] = collections.defaultdict(list)
    cached = [pipe.front(Frame(seq=i, stamp_ns=0, bgr=bgr)).mask for i, bgr in enumerate(frames)]
    for r in range(a.rounds):
        for i, bgr in enumerate(frames):
            fr = Frame(seq=i, stamp_ns=0, bgr=bgr)
            wh = bgr.shape[1::-1]
            for _ in range(2):  # (d) the cached mask of this frame, twice, before any inference on it
                t0, c0 = time.perf_counter(), time.thread_time()
                pipe.rows(cached[i], wh, fr)
                t["cached_no_infer"].append((time.perf_counter() - t0) * 1e3)
                t["cached_no_infer_cpu"].append((time.thread_time() - c0) * 1e3)
            front = pipe.front(fr)
            for key in ("after_infer", "again", "after_sleep"):
                if key == "after_sleep":
                    p0 = time.process_time()
                    time.sleep(0.03)
                    t["sleep_process_cpu"].append((time.process_time() - p0) * 1e3)
                f0 = resource.getrusage(resource.RUSAGE_SELF).ru_minflt
                t0, c0, p0 = time.perf_counter(), time.thread_time(), time.process_time()
                pipe.rows(front.mask, wh, fr)
                t[key].append((time.perf_counter() - t0) * 1e3)
                t[key + "_cpu"].append((time.thread_time() - c0) * 1e3)
                t[key + "_process_cpu"].append((time.process_time() - p0) * 1e3)
                t[key + "_faults"].append(resource.getrusage(resource.RUSAGE_SELF).ru_minflt - f0)
            t["infer"].append(front.timings["infer"])
    print(json.dumps({k: {"n": len(v), "p50_ms": round(float(np.median(v)), 2)} for k, v in t.items()}, indent=1))


if __name__ == "__main__":
    main()
