"""Inference time of candidate INT8 models against the shipped one, interleaved in one process (issue 15 item 4).

    python runs/candidates/infer_ab.py edge/models/croprow_unet_int8.onnx /work/cand/soup70/models/croprow_unet_int8.onnx

Each round runs every model once on the same batch (two 256x256 tiles, as the runtime's two 512 tiles
resized to the input), order rotated each round; onnxruntime with 2 intra-op threads, no spinning, as the
runtime's defaults. Prints the median ms per model and its ratio to the first.
"""

import sys
import time

import numpy as np
import onnxruntime as ort


def session(path: str) -> ort.InferenceSession:
    so = ort.SessionOptions()
    so.intra_op_num_threads = 2
    so.inter_op_num_threads = 1
    so.add_session_config_entry("session.intra_op.allow_spinning", "0")
    return ort.InferenceSession(path, so, providers=["CPUExecutionProvider"])


def main(paths: list[str], rounds: int = 60) -> None:
    sessions = [session(p) for p in paths]
    x = np.random.default_rng(0).normal(size=(2, 3, 256, 256)).astype(np.float32)
    name = sessions[0].get_inputs()[0].name
    for s in sessions:
        s.run(None, {name: x})
    times = [[] for _ in sessions]
    for r in range(rounds):
        order = list(range(len(sessions)))
        order = order[r % len(order):] + order[:r % len(order)]
        for i in order:
            t0 = time.perf_counter()
            sessions[i].run(None, {name: x})
            times[i].append(1e3 * (time.perf_counter() - t0))
    base = float(np.median(times[0]))
    for p, t in zip(paths, times, strict=True):
        print(f"{np.median(t):8.2f} ms  x{np.median(t) / base:.3f}  {p}")


if __name__ == "__main__":
    main(sys.argv[1:])
