"""The daemon with and without ``daemon.overlap``, alternating blocks in ONE process (issue 19, item 2).

    python runs/overlap_ab.py [--replay fixtures/frames] [--blocks 4] [--seconds 8] [--hz 30]
                              [--threads 2] [--json OUT]

A camera double serves the fixture frames (decoded beforehand at the size a camera would deliver,
1280x720, with the D435i intrinsics, so the row-ends stage runs) at ``--hz``; an in-process
``edge.daemon.Daemon`` (real Pipeline, real local Zenoh session) runs on it for ``--seconds`` per
block, overlap on and off alternating (B A A B ...: the order flips every pair). Per block:
frames published per second, frames dropped by the latest-frame slot, and the latency the
daemon itself records (capture -> publish, ms: ``latency_ms`` in its health).
"""

from __future__ import annotations

import argparse
import json
import os
import socket
import sys
import threading
import time
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]


def free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--replay", type=Path, default=ROOT / "fixtures" / "frames")
    ap.add_argument("--blocks", type=int, default=4, help="blocks per setting")
    ap.add_argument("--seconds", type=float, default=8.0)
    ap.add_argument("--hz", type=float, default=30.0)
    ap.add_argument("--threads", type=int, default=2, help="model.threads")
    ap.add_argument("--json", type=Path)
    args = ap.parse_args()

    from edge.camera import d435i_intrinsics
    from edge.config import Config
    from edge.daemon import Daemon
    from edge.notify import Notifier
    from edge.pipeline import Pipeline
    from edge.source import Frame, Source, decode_image

    files = sorted(p for p in args.replay.iterdir() if p.suffix.lower() in (".jpg", ".jpeg", ".png"))
    images = [decode_image(p.read_bytes(), p.name) for p in files]
    h, w = images[0].shape[:2]
    intr = d435i_intrinsics(w, h)

    class Camera(Source):
        name = "camera-double"

        def __init__(self) -> None:
            super().__init__()
            self.seq, self.next_at = 0, time.monotonic()

        def _read(self) -> Frame:
            self.next_at += 1.0 / args.hz
            delay = self.next_at - time.monotonic()
            if delay > 0:
                time.sleep(delay)
            else:
                self.next_at = time.monotonic()
            self.seq += 1
            return Frame(seq=self.seq, stamp_ns=time.time_ns(), bgr=images[self.seq % len(images)],
                         intrinsics=intr, name=f"cam:{self.seq}")

    base = Config.model_validate({"steering": {"mount": {"height_m": 0.6, "pitch_deg": 25.0}}})  # the fixtures' camera mount
    pipeline = None
    blocks: list[dict] = []
    load0 = os.getloadavg()[0]
    order = []
    for i in range(args.blocks):
        order += [True, False] if i % 2 == 0 else [False, True]
    for overlap in order:
        cfg = base.model_copy(update={
            "model": base.model.model_copy(update={"threads": args.threads}),
            "zenoh": base.zenoh.model_copy(update={"mode": "peer", "connect": [], "multicast_scouting": False,
                                                   "listen": [f"tcp/127.0.0.1:{free_port()}"]}),
            "daemon": base.daemon.model_copy(update={"overlap": overlap, "robot": "bench"}),
        })
        if pipeline is None:
            pipeline = Pipeline(cfg)
        pipeline.cfg = cfg
        pipeline.steering.reset() if hasattr(pipeline.steering, "reset") else None
        daemon = Daemon(cfg, pipeline, Camera(), notifier=Notifier({}), open_now=True)
        th = threading.Thread(target=daemon.run, daemon=True)
        cpu0 = time.process_time()
        th.start()
        time.sleep(1.0)  # warm-up: not counted
        p0, d0, n0 = daemon.published, daemon.slot.dropped, len(daemon._latency)
        t0 = time.monotonic()
        time.sleep(args.seconds)
        t1 = time.monotonic()
        p1, d1 = daemon.published, daemon.slot.dropped
        with daemon._stats_lock:
            lat = list(daemon._latency)[n0:]
        daemon.stop_event.set()
        th.join(10)
        daemon.shutdown("block over")
        cpu = time.process_time() - cpu0
        blocks.append({"overlap": overlap, "fps": (p1 - p0) / (t1 - t0), "dropped": d1 - d0,
                       "latency_p50_ms": float(np.median(lat)) if lat else float("nan"),
                       "latency_p95_ms": float(np.percentile(lat, 95)) if lat else float("nan"),
                       "cpu_percent": 100.0 * cpu / (args.seconds + 1.0)})
        b = blocks[-1]
        print(f"overlap {str(overlap):<5} {b['fps']:5.1f} fps  latency p50 {b['latency_p50_ms']:6.1f} ms "
              f"p95 {b['latency_p95_ms']:6.1f} ms  dropped {b['dropped']:4d}  cpu {b['cpu_percent']:.0f} %",
              flush=True)
    summary = {}
    for ov in (True, False):
        bs = [b for b in blocks if b["overlap"] is ov]
        summary["on" if ov else "off"] = {k: float(np.median([b[k] for b in bs]))
                                          for k in ("fps", "latency_p50_ms", "latency_p95_ms", "cpu_percent")}
    on, off = summary["on"], summary["off"]
    report = {"frames": len(files), "frame_size": [w, h], "hz": args.hz, "seconds": args.seconds,
              "threads": args.threads, "load_1min_start": load0, "load_1min_end": os.getloadavg()[0],
              "blocks": blocks, "median": summary,
              "fps_ratio_on_off": on["fps"] / off["fps"], "latency_p50_ratio_on_off": on["latency_p50_ms"] / off["latency_p50_ms"]}
    print(f"median of {args.blocks} blocks each (load {report['load_1min_start']:.1f} -> {report['load_1min_end']:.1f}): "
          f"fps on/off {on['fps']:.1f}/{off['fps']:.1f} = {report['fps_ratio_on_off']:.2f}; latency p50 on/off "
          f"{on['latency_p50_ms']:.1f}/{off['latency_p50_ms']:.1f} ms = {report['latency_p50_ratio_on_off']:.2f}")
    if args.json:
        args.json.parent.mkdir(parents=True, exist_ok=True)
        args.json.write_text(json.dumps(report, indent=2) + "\n")
    return 0


if __name__ == "__main__":
    sys.exit(main())
