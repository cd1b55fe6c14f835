"""Row ends with rows scaled by ``Row.scaled`` (the old ``Pipeline.rows``) vs ``edge.rows.frame.to_frame``
(the new): identical? and the row-ends stage's thread CPU, interleaved, on fixture frames with the
D435i intrinsics and the fixtures' camera mount.

    python runs/rows3_row_ends_check.py [--n 20]
"""

from __future__ import annotations

import argparse
import time
from pathlib import Path

import numpy as np

from edge.camera import d435i_intrinsics
from edge.config import Config
from edge.evidence import strong_support
from edge.pipeline import Pipeline
from edge.rows import extract_rows
from edge.source import Frame, decode_image


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--n", type=int, default=20)
    a = ap.parse_args()
    cfg = Config.model_validate({"steering": {"mount": {"height_m": 0.6, "pitch_deg": 25.0}}})
    p = Pipeline(cfg)
    files = sorted(Path("fixtures/frames").glob("*.jpg"))[: a.n]
    intr = d435i_intrinsics(1280, 720)
    t_old, t_new, n_diff = [], [], 0
    for i, f in enumerate(files):
        bgr = decode_image(f.read_bytes(), f.name, need=p.decode_need)
        fr = Frame(seq=i, stamp_ns=i * 33_333_333, bgr=bgr, name=f.name, intrinsics=intr)
        front = p.front(fr)
        m = front.mask
        h, w = bgr.shape[:2]
        found = extract_rows(m, cfg.rows, threshold=p.rows_threshold)
        old = [r.scaled(w / m.shape[1], h / m.shape[0]) for r in found
               if strong_support(m, r.points, p.threshold) >= cfg.rows.min_strong_support]
        new = p.rows(m, (w, h))
        for _ in range(3):
            c = time.thread_time()
            e_old = p.row_ends(m, old, fr, front.scaled)
            t_old.append(time.thread_time() - c)
            c = time.thread_time()
            e_new = p.row_ends(m, new, fr, front.scaled)
            t_new.append(time.thread_time() - c)
        if (None if e_old is None else [repr(x) for x in e_old]) != (None if e_new is None else [repr(x) for x in e_new]):
            n_diff += 1
    print(f"row ends, thread CPU p50: Row.scaled rows {1e3 * np.median(t_old):.2f} ms, to_frame rows "
          f"{1e3 * np.median(t_new):.2f} ms; frames with different row ends {n_diff} of {len(files)}")


if __name__ == "__main__":
    main()
