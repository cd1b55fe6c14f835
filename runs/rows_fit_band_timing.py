"""Thread-CPU time of extract_rows with the retuned fit band (0.05) against the old one (0.03),
interleaved on the same 200 bench masks as ``python -m edge.rows --bench``: does the wider band cost
time?

    python runs/rows_fit_band_timing.py
"""

from __future__ import annotations

import sys
import time
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))
from edge.config import RowsConfig  # noqa: E402
from edge.rows import _bench_masks, extract_rows  # noqa: E402


def main() -> None:
    masks = _bench_masks(200, 512, seed=0)
    cfgs = {"fit_tol_frac 0.05 (new)": RowsConfig(), "fit_tol_frac 0.03 (old)": RowsConfig(fit_tol_frac=0.03)}
    for cfg in cfgs.values():
        for m in masks[:5]:
            extract_rows(m, cfg)  # warm-up
    cpu: dict[str, list[float]] = {k: [] for k in cfgs}
    for m in masks:
        for name, cfg in cfgs.items():
            c0 = time.thread_time()
            extract_rows(m, cfg)
            cpu[name].append((time.thread_time() - c0) * 1e3)
    for name, v in cpu.items():
        print(f"{name}: thread CPU median {np.median(v):.2f} ms, p95 {np.percentile(v, 95):.2f} ms")


if __name__ == "__main__":
    main()
