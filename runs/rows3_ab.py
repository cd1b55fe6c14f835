"""Row stage old vs new, interleaved mask by mask in ONE process, on cached working masks (issue 19).

    python runs/rows3_ab.py --base 7d3105a [--n 120] [--rounds 2] [--new-set rows.work_height=192]
                            [--new-cache-dir /tmp/rows3 --new-prefix r192] CACHE.npz ...

The old runtime is ``git archive <base> edge`` imported as ``edge_old`` (``runs/speed_ab.py``); both run
``Pipeline.rows`` (extract_rows plus the strong-support evidence check) on the same masks, order flipped
every round; thread CPU per call, median. With ``--new-prefix`` the new side reads the masks of the
cache of that prefix in ``--new-cache-dir`` (a cache resized to another working height). Reports also
how many masks gave different rows (count or kind) and the largest |difference| otherwise.
"""

from __future__ import annotations

import argparse
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent))
from speed_ab import old_package, same_rows  # noqa: E402


def _cfg(Config, sets: list[str]):
    cfg = Config()
    for kv in sets:
        k, v = kv.split("=")
        sec, key = k.split(".")
        cur = getattr(getattr(cfg, sec), key)
        setattr(getattr(cfg, sec), key, v.lower() == "true" if isinstance(cur, bool) else type(cur)(v))
    return cfg


def main() -> int:
    ap = argparse.ArgumentParser()
    ap.add_argument("caches", type=Path, nargs="+")
    ap.add_argument("--base", default="7d3105a")
    ap.add_argument("--n", type=int, default=120)
    ap.add_argument("--rounds", type=int, default=2)
    ap.add_argument("--new-set", nargs="*", default=[])
    ap.add_argument("--new-cache-dir", type=Path)
    ap.add_argument("--new-prefix")
    a = ap.parse_args()
    tmp = Path(tempfile.mkdtemp(prefix="rows3-ab-"))
    old_package(a.base, tmp)
    from edge_old.config import Config as OConfig
    from edge_old.pipeline import Pipeline as OPipeline

    from edge.config import Config
    from edge.pipeline import Pipeline

    po, pn = OPipeline(OConfig()), Pipeline(_cfg(Config, a.new_set))
    for path in a.caches:
        z = np.load(path)
        zn = np.load(a.new_cache_dir / path.name.replace("c-", f"{a.new_prefix}-", 1)) if a.new_prefix else z
        k = min(a.n, len(z["masks"]))
        mo = [z["masks"][i].astype(np.float32) for i in range(k)]
        mn = [zn["masks"][i].astype(np.float32) for i in range(k)]
        fwh = (int(z["frame_w"]), int(z["size"]))
        ro = [po.rows(m, fwh) for m in mo]
        rn = [pn.rows(m, fwh) for m in mn]
        n_diff, worst = same_rows(ro, rn)
        cpu = {"old": [], "new": []}
        for r in range(a.rounds):
            for i in range(k):
                for side in (("old", "new") if (r + i) % 2 == 0 else ("new", "old")):
                    p, m = (po, mo[i]) if side == "old" else (pn, mn[i])
                    c = time.thread_time()
                    p.rows(m, fwh)
                    cpu[side].append(time.thread_time() - c)
        o, n = (1e3 * float(np.median(cpu[s])) for s in ("old", "new"))
        print(f"{path.stem:12s} {k} masks x {a.rounds}: rows thread CPU p50 old {o:.2f} ms, new {n:.2f} ms "
              f"({n / o:.2f}x); masks with different rows {n_diff}, max |diff| otherwise {worst:.3g}", flush=True)
    return 0


if __name__ == "__main__":
    sys.exit(main())
