"""Issue 15, round 26c: would a probability ensemble escape the real-vs-rendered trade of the weight averages?

    python runs/s31/ensemble_eval.py A.onnx B.onnx [C.onnx ...] -- edge-eval|edge-suite ARGS (--model A.onnx)

Runs the project's own `edge-eval` or `edge-suite` with every tile's row probability the mean of the listed
models' (each an INT8 export with the same input size and threshold; the first is the one `--model` names, its
card gives the threshold). An experiment, not a runtime feature: n models cost n times the inference, which item 4
of the issue (<= 1.1x) rules out on the robot; it measures what distilling such an ensemble into one net could be
worth at best.
"""

from __future__ import annotations

import sys
from pathlib import Path

import numpy as np

from edge import inference


def main(argv: list[str]) -> int:
    if "--" not in argv:
        print("ensemble_eval: usage: ensemble_eval.py A.onnx B.onnx ... -- edge-eval|edge-suite ARGS", file=sys.stderr)
        return 2
    cut = argv.index("--")
    models, (tool, *args) = [Path(p) for p in argv[:cut]], argv[cut + 1:]
    others: dict[Path, list[inference.RowModel]] = {}
    base_predict = inference.RowModel.predict

    def predict(self: inference.RowModel, tiles):  # noqa: ANN001
        if self.info.path.resolve() != models[0].resolve():
            return base_predict(self, tiles)
        if self.info.path not in others:
            others[self.info.path] = [inference.RowModel(p, threads=2) for p in models[1:]]
        probs = [base_predict(self, tiles)] + [base_predict(m, tiles) for m in others[self.info.path]]
        return np.mean(probs, axis=0, dtype=np.float32)

    inference.RowModel.predict = predict
    if tool == "edge-eval":
        from lab.evaluate import main as run
    elif tool == "edge-suite":
        from lab.suite import main as run
    else:
        print(f"ensemble_eval: {tool!r}: edge-eval or edge-suite", file=sys.stderr)
        return 2
    return run(args)


if __name__ == "__main__":
    raise SystemExit(main(sys.argv[1:]))
