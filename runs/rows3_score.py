"""Accuracy of the row stage on the cached masks at one setting, 4 decimals (``runs/prior_eval.py score``).

    python runs/rows3_score.py [--set rows.work_height=192 ...] CACHE.npz ...
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent))
from prior_eval import score  # noqa: E402


def main() -> int:
    ap = argparse.ArgumentParser()
    ap.add_argument("caches", type=Path, nargs="+")
    ap.add_argument("--set", nargs="*", default=[])
    a = ap.parse_args()
    for p in a.caches:
        g = score(p, a.set, quiet=True)
        f = {k: ("None" if g.get(k) is None else f"{g[k]:.4f}")
             for k in ("crda", "row_precision", "row_recall", "centre_hit_rate", "centre_angle_err_deg")}
        print(f"{p.stem:12s} {' '.join(a.set) or 'default':28s} CRDA {f['crda']} P {f['row_precision']} "
              f"R {f['row_recall']} hit {f['centre_hit_rate']} ang {f['centre_angle_err_deg']}", flush=True)
    return 0


if __name__ == "__main__":
    sys.exit(main())
