"""Issue 19: the full row search (``Pipeline.rows`` without a previous frame) on the 40 key-frame
fixture masks: p50 over 2 rounds, then (with any argument) a cProfile of one round, by cumulative time.

    python runs/s16/profile_search.py [profile]
"""
import cProfile
import pstats
import sys
import time
from pathlib import Path

import cv2
import numpy as np

from edge.config import Config
from edge.pipeline import Pipeline
from edge.source import Frame

pipe = Pipeline(Config())
masks = []
for i, f in enumerate(sorted(Path("fixtures/frames").glob("*.jpg"))):
    bgr = cv2.imread(str(f), cv2.IMREAD_COLOR)
    masks.append((pipe.front(Frame(seq=i, stamp_ns=0, bgr=bgr)).mask, bgr.shape[1::-1]))


def one_round() -> list[float]:
    ts = []
    for mask, wh in masks:
        pipe.reset()
        t = time.perf_counter()
        pipe.rows(mask, wh)
        ts.append(time.perf_counter() - t)
    return ts


one_round()
ts = one_round() + one_round()
print(f"{len(masks)} masks {masks[0][0].shape}: full search p50 {1000 * np.median(ts):.2f} ms, mean {1000 * np.mean(ts):.2f} ms")
if len(sys.argv) > 1:
    pr = cProfile.Profile()
    pr.enable()
    one_round()
    pr.disable()
    pstats.Stats(pr).sort_stats("cumtime").print_stats("edge", 30)
