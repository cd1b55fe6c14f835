"""Issue 19: where the INT8 model's time goes, per operator type (onnxruntime's profiler, a batch of
the two tiles of a frame, 12 runs, 2 threads).

    python runs/s16/op_profile.py edge/models/croprow_unet_int8.onnx
"""
import collections
import json
import os
import sys
import tempfile

import numpy as np
import onnxruntime as ort

so = ort.SessionOptions()
so.intra_op_num_threads = 2
so.enable_profiling = True
so.profile_file_prefix = os.path.join(tempfile.mkdtemp(), "ort")
so.add_session_config_entry("session.intra_op.allow_spinning", "0")
s = ort.InferenceSession(sys.argv[1], so, providers=["CPUExecutionProvider"])
x = np.random.default_rng(0).random((2, 3, 256, 256), dtype=np.float32)
N = 12
for _ in range(N):
    s.run(None, {s.get_inputs()[0].name: x})
with open(s.end_profiling()) as f:
    events = json.load(f)
dur: collections.Counter = collections.Counter()
count: collections.Counter = collections.Counter()
for e in events:
    if e.get("cat") == "Node" and e["name"].endswith("_kernel_time"):
        dur[e["args"]["op_name"]] += e["dur"]
        count[e["args"]["op_name"]] += 1
total = sum(dur.values())
for op, d in dur.most_common():
    print(f"{op:20s} {d / N / 1000:7.2f} ms/run {100 * d / total:5.1f} %  nodes {count[op] // N}")
print(f"all kernels {total / N / 1000:.2f} ms/run")
