"""rows.work_height settings interleaved frame by frame in ONE process (issue 19): what a coarser working grid
is worth per stage, on the same decoded frames, model file and machine load.

    python runs/workgrid/work_height_ab.py [--replay fixtures/frames] [--heights 256 192 160] [--rounds 3]

One Pipeline per height (its own onnxruntime session, 2 threads); every frame runs through each of them in
an order rotated every frame. Prints the median of every stage (wall ms, ``Result.timings_ms``) per height,
its ratio to the first height, and the outside-inference share ((total - infer) / total).
"""

from __future__ import annotations

import argparse
import statistics
import time
from pathlib import Path

import cv2

from edge.config import Config
from edge.pipeline import Pipeline
from edge.source import Frame

STAGES = ("quality", "tile", "infer", "stitch", "rows", "row_ends", "steering")


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--replay", type=Path, default=Path("fixtures/frames"))
    ap.add_argument("--heights", type=int, nargs="+", default=[256, 192, 160])
    ap.add_argument("--rounds", type=int, default=3)
    a = ap.parse_args()
    pipes = {}
    for h in a.heights:
        cfg = Config()
        cfg.rows.work_height = h
        pipes[h] = Pipeline(cfg)
    frames = [cv2.imread(str(p)) for p in sorted(a.replay.glob("*.jpg"))]
    times: dict[int, dict[str, list[float]]] = {h: {s: [] for s in (*STAGES, "total")} for h in a.heights}
    seq = 0
    for rnd in range(a.rounds + 1):  # round 0 warms up
        for i, bgr in enumerate(frames):
            order = a.heights[i % len(a.heights):] + a.heights[:i % len(a.heights)]
            for h in order:
                seq += 1
                t0 = time.perf_counter()
                res = pipes[h].process(Frame(seq=seq, stamp_ns=time.time_ns(), bgr=bgr))
                total = (time.perf_counter() - t0) * 1e3
                if rnd == 0:
                    continue
                for s in STAGES:
                    times[h][s].append(res.timings_ms.get(s, 0.0))
                times[h]["total"].append(total)
    base = a.heights[0]
    med = {h: {s: statistics.median(v) for s, v in t.items()} for h, t in times.items()}
    print(f"{len(frames)} frames x {a.rounds} rounds, median wall ms per stage (ratio to work_height {base})")
    print("| stage | " + " | ".join(f"{h}" for h in a.heights) + " |")
    print("|---|" + "---|" * len(a.heights))
    for s in (*STAGES, "total"):
        print(f"| {s} | " + " | ".join(f"{med[h][s]:.2f} ({med[h][s] / max(med[base][s], 1e-9):.2f}x)"
                                     for h in a.heights) + " |")
    share = {h: statistics.median((t - i) / t for t, i in zip(times[h]["total"], times[h]["infer"], strict=True))
             for h in a.heights}
    print("| outside share | " + " | ".join(f"{share[h]:.3f}" for h in a.heights) + " |")


if __name__ == "__main__":
    main()
