"""Inference time of candidate INT8 models against the shipped one, interleaved in one process (issue 15 item 4).

    python runs/candidates/infer_ab.py edge/models/croprow_unet_int8.onnx /work/cand/soup70/models/croprow_unet_int8.onnx

Each round runs every model once on the same two 512 x 512 BGR tiles (the runtime's two tiles of a 16:9
frame), order rotated each round: the runtime's preprocessing (``edge.inference.preprocess_into``, which
area-resizes the tiles to the model's input side: 256 px for the shipped net, none for a 512 px fold-stem
net) and the session (``edge.inference.RowModel``'s: 2 intra-op threads, no spinning). Prints per model the
median session ms and its ratio to the first model's, then the same for preprocessing + session.
"""

import sys
import time

import numpy as np

from edge.inference import RowModel, preprocess_into


def main(paths: list[str], rounds: int = 60) -> None:
    models = [RowModel(p) for p in paths]
    tiles = list(np.random.default_rng(0).integers(0, 256, (2, 512, 512, 3), np.uint8))
    bufs = [preprocess_into(tiles, m.input_size, None) for m in models]
    names = [m.session.get_inputs()[0].name for m in models]
    for m, b, n in zip(models, bufs, names, strict=True):
        m.session.run(None, {n: b})
    sess = [[] for _ in models]
    both = [[] for _ in models]
    for r in range(rounds):
        order = list(range(len(models)))
        order = order[r % len(order):] + order[:r % len(order)]
        for i in order:
            t0 = time.perf_counter()
            x = preprocess_into(tiles, models[i].input_size, bufs[i])
            t1 = time.perf_counter()
            models[i].session.run(None, {names[i]: x})
            t2 = time.perf_counter()
            sess[i].append(1e3 * (t2 - t1))
            both[i].append(1e3 * (t2 - t0))
    s0, b0 = float(np.median(sess[0])), float(np.median(both[0]))
    for p, m, s, b in zip(paths, models, sess, both, strict=True):
        print(f"session {np.median(s):8.2f} ms  x{np.median(s) / s0:.3f}   with preprocessing {np.median(b):8.2f} ms  "
              f"x{np.median(b) / b0:.3f}   input {m.input_size} px  {p}")


if __name__ == "__main__":
    main(sys.argv[1:])
