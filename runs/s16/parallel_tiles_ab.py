"""Issue 19: could the two tiles of a frame run faster as two 1-thread sessions side by side than as
one 2-thread batch? Interleaved in one process, 15 rounds (the first 3 dropped).

    python runs/s16/parallel_tiles_ab.py
"""
import time
from concurrent.futures import ThreadPoolExecutor

import numpy as np
import onnxruntime as ort

M = "edge/models/croprow_unet_int8.onnx"


def session(threads: int) -> ort.InferenceSession:
    so = ort.SessionOptions()
    so.intra_op_num_threads, so.inter_op_num_threads = threads, 1
    so.add_session_config_entry("session.intra_op.allow_spinning", "0")
    return ort.InferenceSession(M, so, providers=["CPUExecutionProvider"])


s2, a, b = session(2), session(1), session(1)
x = np.random.default_rng(0).random((2, 3, 256, 256), dtype=np.float32)
pool = ThreadPoolExecutor(2)
R: dict[str, list[float]] = {"one session, 2 threads, batch of 2 tiles": [], "one session, 1 thread, 1 tile": [],
                             "two 1-thread sessions side by side, 1 tile each": []}
for _ in range(15):
    t = time.perf_counter()
    s2.run(None, {"image": x})
    R["one session, 2 threads, batch of 2 tiles"].append(time.perf_counter() - t)
    t = time.perf_counter()
    a.run(None, {"image": x[:1]})
    R["one session, 1 thread, 1 tile"].append(time.perf_counter() - t)
    t = time.perf_counter()
    f1, f2 = pool.submit(a.run, None, {"image": x[:1]}), pool.submit(b.run, None, {"image": x[1:]})
    f1.result(), f2.result()
    R["two 1-thread sessions side by side, 1 tile each"].append(time.perf_counter() - t)
for k, v in R.items():
    print(f"{k:50s} {1000 * np.median(v[3:]):6.1f} ms")
