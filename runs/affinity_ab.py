"""``model.thread_affinity`` end to end: two pipelines in ONE process, frames alternating (issue 19).

    python runs/affinity_ab.py [--affinity 2] [--replay fixtures/frames] [--rounds 3] [--json OUT]

Pipeline A has the default settings, pipeline B ``model.thread_affinity`` (its second intra-op thread
pinned); both decode the same fixture frames (reduced, as the replay does) carrying the D435i
intrinsics (so the row-ends stage runs) and process them in turn, A B / B A flipped every frame.
Reported: wall p50 of the inference stage and of decode + process, and B/A.
"""

from __future__ import annotations

import argparse
import json
import os
import sys
import time
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--affinity", default="2")
    ap.add_argument("--replay", type=Path, default=ROOT / "fixtures" / "frames")
    ap.add_argument("--rounds", type=int, default=3)
    ap.add_argument("--json", type=Path)
    args = ap.parse_args()

    from edge.camera import d435i_intrinsics
    from edge.config import Config
    from edge.pipeline import Pipeline
    from edge.source import Frame, decode_image

    base = Config.model_validate({"steering": {"mount": {"height_m": 0.6, "pitch_deg": 25.0}}})  # the fixtures' camera mount
    pinned = base.model_copy(update={"model": base.model.model_copy(update={"thread_affinity": args.affinity})})
    pipes = {"default": Pipeline(base), "pinned": Pipeline(pinned)}
    files = sorted(p for p in args.replay.iterdir() if p.suffix.lower() in (".jpg", ".jpeg", ".png"))
    datas = [p.read_bytes() for p in files]
    intr = d435i_intrinsics(1280, 720)
    per = {k: {"infer": [], "end_to_end": []} for k in pipes}
    load0 = os.getloadavg()[0]
    for r in range(args.rounds):
        for i, d in enumerate(datas):
            for k in (("default", "pinned") if (r + i) % 2 == 0 else ("pinned", "default")):
                p = pipes[k]
                t0 = time.perf_counter()
                bgr = decode_image(d, files[i].name, need=p.decode_need)
                res = p.process(Frame(seq=i, stamp_ns=i * 33_333_333, bgr=bgr, intrinsics=intr, name=files[i].name))
                per[k]["end_to_end"].append((time.perf_counter() - t0) * 1e3)
                per[k]["infer"].append(res.timings_ms["infer"])
    p50 = {k: {s: float(np.median(v)) for s, v in d.items()} for k, d in per.items()}
    report = {"affinity": args.affinity, "frames": len(files), "rounds": args.rounds, "load_1min_start": load0,
              "load_1min_end": os.getloadavg()[0], "p50_ms": p50,
              "ratio_pinned_default": {s: p50["pinned"][s] / p50["default"][s] for s in ("infer", "end_to_end")}}
    print(f"thread_affinity={args.affinity!r} vs default, {len(files)} frames x {args.rounds} rounds alternating, "
          f"load {load0:.1f} -> {report['load_1min_end']:.1f}")
    for s in ("infer", "end_to_end"):
        print(f"  {s:<11} p50 default {p50['default'][s]:7.2f} ms  pinned {p50['pinned'][s]:7.2f} ms  "
              f"({report['ratio_pinned_default'][s]:.2f}x)")
    if args.json:
        args.json.parent.mkdir(parents=True, exist_ok=True)
        args.json.write_text(json.dumps(report, indent=2) + "\n")
    return 0


if __name__ == "__main__":
    sys.exit(main())
