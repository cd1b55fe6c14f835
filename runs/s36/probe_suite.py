"""Round 36's probes: edge-suite with every image, after its condition, passed through ``transform`` before the
model and the baseline see it (``lab.evaluate.Evaluator.predict`` wrapped), on ../shared/crdld/val with the
20-frame rendered sets from /work/data/suite-render."""
import sys
from collections.abc import Callable

import numpy as np

from lab import suite
from lab.evaluate import Evaluator


def run(transform: Callable[[np.ndarray], np.ndarray], out: str, conditions: str | None, extra: list[str]) -> int:
    """Score the suite into ``out`` (``conditions``: a comma list, None for all; ``extra``: more edge-suite options)."""
    orig = Evaluator.predict

    def predict(self, bgr, *a, **k):
        return orig(self, transform(bgr), *a, **k)

    Evaluator.predict = predict
    conds = ["--conditions", conditions] if conditions else []
    return suite.main(["../shared/crdld/val", "--out", out, *conds, *extra, "--rendered", "20",
                       "--render-dir", "/work/data/suite-render", "--no-progress"])


if __name__ == "__main__":
    sys.exit("probe_suite.py is a helper: run soilwb_probe.py or grey_probe.py")
