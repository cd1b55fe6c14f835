"""Round 36 probe: every suite image made grey (luma only, as a mono camera sees it) before the model and the
baseline, so that the rendered crops, on rendered and on real soil, and the held-out crops are scored as a mono
camera would see them (the suite itself has greyscale only for the val images).

    python runs/s36/grey_probe.py OUT [CONDITIONS] [--model M.onnx]      (repository root, venv active)
"""
import sys

from export.conditions import greyscale
from lab import suite
from lab.evaluate import Evaluator

orig = Evaluator.predict


def predict(self, bgr, *a, **k):
    return orig(self, greyscale(bgr), *a, **k)


Evaluator.predict = predict
args = sys.argv[1:]
out, rest = args[0], args[1:]
conds = ["--conditions", rest.pop(0)] if rest and not rest[0].startswith("--") else []
sys.exit(suite.main(["../shared/crdld/val", "--out", out, *conds, *rest, "--rendered", "20",
                     "--render-dir", "/work/data/suite-render", "--no-progress"]))
