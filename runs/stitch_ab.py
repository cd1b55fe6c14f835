"""stitch() old vs new, interleaved in one process: bit-identical, and its thread CPU (issue 19).

    python runs/stitch_ab.py [BASE]   (BASE: git revision of the old edge/tiling.py, default 77e5234)
"""

from __future__ import annotations

import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np


def main() -> int:
    base = sys.argv[1] if len(sys.argv) > 1 else "77e5234"
    src = subprocess.run(["git", "show", f"{base}:edge/tiling.py"], capture_output=True, text=True,
                         check=True).stdout
    d = Path(tempfile.mkdtemp())
    (d / "tiling_old.py").write_text(src)
    sys.path.insert(0, str(d))
    import tiling_old as old

    import edge.tiling as new

    rng = np.random.default_rng(0)
    cases = 0
    for w, h, mode in ((640, 360, "tiles"), (1280, 720, "tiles"), (848, 480, "tiles"), (640, 360, "squash"),
                       (720, 1280, "tiles")):
        plan, plan_old = new.plan_tiles(w, h, 512, 64, mode), old.plan_tiles(w, h, 512, 64, mode)
        probs = rng.random((plan.n, 256, 256)).astype(np.float32)
        for out_hw in ((256, 455), (h, w), (128, 228)):
            assert np.array_equal(old.stitch(probs, plan_old, out_hw), new.stitch(probs, plan, out_hw)), (w, h, mode)
            cases += 1
    plan, plan_old = new.plan_tiles(640, 360, 512, 64, "tiles"), old.plan_tiles(640, 360, 512, 64, "tiles")
    probs = rng.random((plan.n, 256, 256)).astype(np.float32)
    spent = {"old": 0.0, "new": 0.0}
    rounds = 300
    for r in range(rounds):
        for k in (("old", "new") if r % 2 == 0 else ("new", "old")):
            t = time.thread_time()
            if k == "old":
                old.stitch(probs, plan_old, (256, 455))
            else:
                new.stitch(probs, plan, (256, 455))
            spent[k] += time.thread_time() - t
    o, n = spent["old"] / rounds * 1e3, spent["new"] / rounds * 1e3
    print(f"bit-identical ({cases} plan/size cases); stitch of 2 tiles to 455x256, thread CPU mean over {rounds} "
          f"interleaved: old ({base}) {o:.3f} ms, new {n:.3f} ms ({n / o:.2f}x)")
    return 0


if __name__ == "__main__":
    sys.exit(main())
