"""Issue 15: does a model's mask stop where the crop rows stop? On held-out ``headland`` renders (seed 2; training
used seed 1), each frame's rows end 0.5-12 m ahead; its label stops at the last plant, and the same frame's label with
the end moved out of sight (``render_one(..., end_ahead_m=1000.0)``, the same draws) gives the rows' continuation
past the end. Per model (the runtime's ``Pipeline.mask``, threshold from the model card), over all frames:

  on_row  share of the labelled row pixels (before the end) with mask >= threshold within 2 px
  leak    share of the continuation past the end (from 12 px beyond the last plant on) with mask >= threshold:
          the rows a model draws on where no plant grows, which the end-of-row tracker reads as rows going on

    python runs/candidates/row_end_leak.py [--frames N] [--cache FILE.npz] NAME=MODEL.onnx ...   (repo root, venv active)

--cache keeps the rendered frames (the same for every model) in FILE.npz, so a later call does not render them again.
"""
from __future__ import annotations

import argparse
from pathlib import Path

import cv2
import numpy as np

from edge.config import load_config
from edge.pipeline import Pipeline
from lab.render_set import render_one


def frame_pair(i: int, seed: int = 2) -> tuple[np.ndarray, np.ndarray, np.ndarray, float]:
    """(image, label, continuation past the end, end metres ahead) of held-out headland frame ``i``."""
    img, lab, rec = render_one("headland", seed, i)
    _, lab_far, _ = render_one("headland", seed, i, end_ahead_m=1000.0)
    on = lab > 127
    near_end = cv2.dilate(on.astype(np.uint8), np.ones((25, 25), np.uint8)) > 0   # 12 px past the last plant
    return img, on, (lab_far > 127) & ~near_end, rec["end_ahead_m"]


def frames(n: int, cache: Path | None) -> list[tuple[np.ndarray, np.ndarray, np.ndarray, float]]:
    """``frame_pair`` of frames 0 .. n-1, from ``cache`` when it holds them (rendered and saved there otherwise)."""
    if cache is not None and cache.is_file():
        z = np.load(cache)
        if len(z["ahead"]) == n:
            return list(zip(z["img"], z["on"], z["past"], z["ahead"].tolist(), strict=True))
    out = [frame_pair(i) for i in range(n)]
    if cache is not None:
        cache.parent.mkdir(parents=True, exist_ok=True)
        np.savez(cache, img=np.stack([f[0] for f in out]), on=np.stack([f[1] for f in out]),
                 past=np.stack([f[2] for f in out]), ahead=np.array([f[3] for f in out]))
    return out


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--frames", type=int, default=40)
    ap.add_argument("--cache", type=Path, help="keep the rendered frames in this .npz (reused when it holds --frames)")
    ap.add_argument("models", nargs="+", help="NAME=MODEL.onnx")
    a = ap.parse_args()
    pipes = {}
    for spec in a.models:
        name, path = spec.split("=", 1)
        pipes[name] = Pipeline(load_config(None, overrides={"model": {"path": path}}))
    tot = {k: np.zeros(4) for k in pipes}   # on hits, on px, leak hits, leak px
    near = {k: np.zeros(2) for k in pipes}  # leak within 4 m ends only
    for img, on, past, ahead in frames(a.frames, a.cache):
        for k, p in pipes.items():
            m = p.mask(img)
            m = cv2.resize(m, (on.shape[1], on.shape[0]), interpolation=cv2.INTER_LINEAR)
            hit = cv2.dilate((m >= p.threshold).astype(np.uint8), np.ones((5, 5), np.uint8)) > 0
            tot[k] += [(hit & on).sum(), on.sum(), (hit & past).sum(), past.sum()]
            if ahead <= 4.0:
                near[k] += [(hit & past).sum(), past.sum()]
    print(f"{a.frames} held-out headland frames (seed 2), ends 0.5-12 m ahead")
    print("| model | on_row | leak (all) | leak (ends <= 4 m ahead) |")
    print("|---|---|---|---|")
    for k, t in tot.items():
        print(f"| {k} | {t[0] / max(t[1], 1):.3f} | {t[2] / max(t[3], 1):.3f} | {near[k][0] / max(near[k][1], 1):.3f} |")


if __name__ == "__main__":
    main()
