#!/bin/bash
# The suite's held-out crops (crop:onion, crop:brassica: rendered crops no training profile renders, lab/suite.py
# HELD_OUT) for candidates already scored, each from its INT8 export in /work/cand/NAME/models (the shipped file
# for gds-50avg): runs/candidates/NAME/suite-heldout/. Repository root, venv active:
#   bash runs/s34/heldout.sh NAME...
set -euo pipefail
for n in "$@"; do
  m=/work/cand/$n/models/croprow_unet_int8.onnx
  [ "$n" = gds-50avg ] && m=edge/models/croprow_unet_int8.onnx
  [ -f "$m" ] || { echo "heldout.sh: $n: no $m" >&2; continue; }
  edge-suite ../shared/crdld/val --out runs/candidates/$n/suite-heldout --conditions crop:onion,crop:brassica \
    --rendered 20 --render-dir /work/data/suite-render --model "$m" --no-progress > /dev/null
done
