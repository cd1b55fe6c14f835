"""Issue 19: does the row stage between two inferences slow the next one (caches, thread wake-up)?
``RowModel.predict`` on the tiles of 12 fixture frames: back to back, right after a row search, and
after a 30 ms sleep; 3 rounds, medians.

    python runs/s16/predict_after_rows.py
"""
import time
from pathlib import Path

import cv2
import numpy as np

from edge.config import Config
from edge.pipeline import Pipeline
from edge.source import Frame
from edge.tiling import cut_scaled, scale_frame

pipe = Pipeline(Config())
m = pipe.model
imgs = [cv2.imread(str(f)) for f in sorted(Path("fixtures/frames").glob("*.jpg"))[:12]]


def tiles(bgr: np.ndarray) -> np.ndarray:
    plan = pipe.plan(bgr.shape[1], bgr.shape[0])
    return cut_scaled(scale_frame(bgr, plan, m.input_size, checked=True), plan, m.input_size)


T = [tiles(b) for b in imgs]
R: dict[str, list[float]] = {"back to back": [], "right after a row search": [], "after a 30 ms sleep": []}
for _ in range(3):
    for t_ in T:
        t = time.perf_counter()
        m.predict(t_)
        R["back to back"].append(time.perf_counter() - t)
    for i, b in enumerate(imgs):
        front = pipe.front(Frame(seq=i, stamp_ns=0, bgr=b))
        pipe.reset()
        pipe.rows(front.mask, b.shape[1::-1])
        t = time.perf_counter()
        m.predict(T[i])
        R["right after a row search"].append(time.perf_counter() - t)
    for t_ in T:
        time.sleep(0.03)
        t = time.perf_counter()
        m.predict(t_)
        R["after a 30 ms sleep"].append(time.perf_counter() - t)
for k, v in R.items():
    print(f"predict, {k}: {1000 * np.median(v):.1f} ms")
