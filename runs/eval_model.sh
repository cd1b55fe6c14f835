#!/usr/bin/env bash
# The standard evaluation of the model in edge/models (the card's figures): CRDLD val (both tiling modes and the
# classical baseline), the fp32 model, val's colour variants, the rendered fixtures. Repo root, venv active,
# ../shared/crdld present. Called by runs/ship-wise.sh and runs/finalize.sh.
set -euo pipefail
edge-eval ../shared/crdld/val --out runs/eval-val --no-progress > runs/eval-val.txt
edge-eval ../shared/crdld/val --out runs/eval-val-fp32 --model edge/models/croprow_unet_fp32.onnx --mode tiles --no-baseline --no-progress > runs/eval-val-fp32.txt
for t in grey hue+30 hue-30 dark; do
  edge-eval ../shared/crdld/val --out runs/eval-val-$t --transform $t --mode tiles --no-progress > runs/eval-val-$t.txt
done
edge-eval fixtures --out runs/eval-fixtures --no-progress > runs/eval-fixtures.txt
