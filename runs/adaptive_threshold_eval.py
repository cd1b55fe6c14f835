"""A per-frame mask threshold that follows the mask's own confidence, scored on cached masks (issue 15; measured, not taken).

    python runs/prior_eval.py cache ../shared/crdld/val /tmp/c-val.npz [--condition greyscale]
    python runs/adaptive_threshold_eval.py REF FLOOR /tmp/c-val.npz /tmp/c-greyscale.npz ...

For each cached working mask the rows are found at the pipeline's threshold (the model card's) scaled by
clip(p99(mask) / REF, FLOOR, 1) (REF <= 0: unscaled), scored by ``runs/prior_eval.py score``. Prints the
median p99 of each cache and its score line. docs/experiments.md has the results.
"""

from __future__ import annotations

import sys
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent))
from prior_eval import score  # noqa: E402


def main(argv: list[str]) -> int:
    if len(argv) < 3:
        print(__doc__.strip().splitlines()[0], file=sys.stderr)
        return 2
    ref, floor = float(argv[0]), float(argv[1])

    def factor(m: np.ndarray) -> float:
        return 1.0 if ref <= 0 else float(np.clip(np.percentile(m, 99) / ref, floor, 1.0))

    for path in map(Path, argv[2:]):
        masks = np.load(path)["masks"]
        print(f"{path}: median p99 {np.median([np.percentile(m.astype(np.float32), 99) for m in masks]):.3f}; "
              f"ref {ref} floor {floor}:", flush=True)
        score(path, [], factor=factor)
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
