"""Issue 19: the shipped INT8 model against its FP32 parent on this CPU, one 256x256 tile, 2 threads,
interleaved in one process (12 rounds, the first 2 dropped).

    python runs/s16/precision_ab.py
"""
import time

import numpy as np
import onnxruntime as ort


def session(path: str, threads: int = 2) -> ort.InferenceSession:
    so = ort.SessionOptions()
    so.intra_op_num_threads = threads
    so.add_session_config_entry("session.intra_op.allow_spinning", "0")
    return ort.InferenceSession(path, so, providers=["CPUExecutionProvider"])


S = {k: session(f"edge/models/croprow_unet_{k}.onnx") for k in ("int8", "fp32")}
inp = S["int8"].get_inputs()[0]
x = np.random.default_rng(0).random((1, 3, 256, 256), dtype=np.float32)
T: dict[str, list[float]] = {k: [] for k in S}
for _ in range(12):
    for k, s in S.items():
        t = time.perf_counter()
        s.run(None, {inp.name: x})
        T[k].append(time.perf_counter() - t)
for k, v in T.items():
    print(f"{k}: median {1000 * np.median(v[2:]):.1f} ms per tile")
