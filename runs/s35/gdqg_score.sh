#!/bin/bash
# Round 35 probe: score gdqg (runs/gdqg/COMMAND.txt) with the grey-world correction before the model, beside the
# shipped gds with the same correction and gdq2 (its recipe's run without it) on the same 20-image suite.
#   bash runs/s35/gdqg_score.sh      (repository root, venv active, after gdqg's training)
set -euo pipefail
m=/work/cand/gdqg/models/croprow_unet_int8.onnx
edge-export runs/gdqg/last.pt --out /work/cand/gdqg/models --calib ../shared/crdld/unlabelled/image \
  --val ../shared/crdld/val --val-limit 20 --name gdqg > /dev/null
WB=grey SUITE_ARGS="--model $m" python runs/s35/greyworld_probe.py runs/candidates/gdqg/val-greyworld clean,greyscale
WB=grey SUITE_ARGS="--limit 20 --model $m" python runs/s35/greyworld_probe.py runs/candidates/gdqg/suite-greyworld
WB=grey SUITE_ARGS="--limit 20" python runs/s35/greyworld_probe.py runs/s35/gds-greyworld/suite20
bash runs/s35/soil.sh gdq2=/work/cand/gdq2/models/croprow_unet_int8.onnx
python3 runs/candidates/compare.py runs/candidates/gds-50avg/suite/suite.json runs/candidates/gdq2/suite/suite.json \
  runs/candidates/gdq2/suite-soil/suite.json runs/s35/gds-greyworld/suite20/suite.json \
  runs/candidates/gdqg/suite-greyworld/suite.json > runs/s35/compare-gdqg.txt
