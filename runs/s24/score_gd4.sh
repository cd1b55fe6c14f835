#!/bin/bash
# The shipped gd4 (INT8) scored on this session's CPU (2-core AMD EPYC, AVX-512 VNNI), as runs/candidates/score.sh
# scores a candidate, so that fold1 and its soups are compared on the same CPU.
set -euo pipefail
edge-eval ../shared/crdld/val --model edge/models/croprow_unet_int8.onnx --mode tiles --no-baseline --out runs/s24/gd4/eval-val --no-progress
edge-suite ../shared/crdld/val --out runs/s24/gd4/suite --limit 20 --rendered 20 --render-dir /work/data/suite-render \
  --model edge/models/croprow_unet_int8.onnx --no-progress
