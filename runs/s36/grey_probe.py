"""Round 36 probe: every suite image made grey (luma only, as a mono camera sees it) before the model and the
baseline, so that the rendered crops, on rendered and on real soil, and the held-out crops are scored as a mono
camera would see them (the suite itself has greyscale only for the val images).

    python runs/s36/grey_probe.py OUT [CONDITIONS] [--model M.onnx]      (repository root, venv active)
"""
import sys

from probe_suite import run

from export.conditions import greyscale

args = sys.argv[1:]
out, rest = args[0], args[1:]
conditions = rest.pop(0) if rest and not rest[0].startswith("--") else None
sys.exit(run(greyscale, out, conditions, rest))
