#!/bin/bash
# Score one issue-15 candidate as every round did (runs/candidates/COMMANDS.sh): INT8 export, val, the 20-image suite.
#   bash runs/candidates/score.sh NAME CHECKPOINT [int8|fp32]   (repository root, venv active)
# int8 (the default, what ships) writes runs/candidates/NAME/{eval-val,suite}; fp32 (a teacher's targets, which
# are computed in fp32) scores the exported fp32 graph into runs/candidates/NAME-fp32/ instead.
set -euo pipefail
name=$1; ck=$2; precision=${3:-int8}; d=/work/cand/$name
case $precision in
  int8) out=runs/candidates/$name ;;
  fp32) out=runs/candidates/$name-fp32 ;;
  *) echo "score.sh: precision must be int8 or fp32, not '$precision'" >&2; exit 2 ;;
esac
model=$d/models/croprow_unet_$precision.onnx
edge-export "$ck" --out $d/models --calib ../shared/crdld/unlabelled/image --val ../shared/crdld/val --val-limit 20 --name "$name"
edge-eval ../shared/crdld/val --model "$model" --mode tiles --no-baseline --out $out/eval-val --no-progress
edge-suite ../shared/crdld/val --out $out/suite --limit 20 --rendered 20 --render-dir /work/data/suite-render \
  --model "$model" --no-progress
