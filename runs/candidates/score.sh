#!/bin/bash
# Score one issue-15 candidate as every round did (runs/candidates/COMMANDS.sh): INT8 export, val, the 20-image suite.
#   bash runs/candidates/score.sh NAME CHECKPOINT     (repository root, venv active; writes runs/candidates/NAME/)
set -euo pipefail
name=$1; ck=$2; d=/work/cand/$name
edge-export "$ck" --out $d/models --calib ../shared/crdld/unlabelled/image --val ../shared/crdld/val --val-limit 20 --name "$name"
edge-eval ../shared/crdld/val --model $d/models/croprow_unet_int8.onnx --mode tiles --no-baseline --out runs/candidates/$name/eval-val --no-progress
edge-suite ../shared/crdld/val --out runs/candidates/$name/suite --limit 20 --rendered 20 --render-dir /work/data/suite-render \
  --model $d/models/croprow_unet_int8.onnx --no-progress
