#!/bin/bash
# Score the wide teacher (fp32, as a teacher's targets are computed) beside the shipped gd4's fp32 export,
# on this CPU: all of val through the tiles and the 20-image suite (runs/s23/gd4-fp32-{val,suite}).
#   bash runs/s23/score_teacher.sh CHECKPOINT NAME     (repository root, venv active)
set -euo pipefail
ck=$1; name=$2; d=/work/cand/$name
edge-export "$ck" --out $d/models --calib ../shared/crdld/unlabelled/image --val ../shared/crdld/val --val-limit 20 --name "$name"
edge-eval ../shared/crdld/val --model $d/models/croprow_unet_fp32.onnx --mode tiles --no-baseline --out runs/s23/$name-fp32-val --no-progress \
  > runs/s23/$name-fp32-val.txt 2>&1
edge-suite ../shared/crdld/val --out runs/s23/$name-fp32-suite --limit 20 --rendered 20 --render-dir /work/data/suite-render \
  --model $d/models/croprow_unet_fp32.onnx --no-progress > runs/s23/$name-fp32-suite.txt 2>&1
python3 runs/candidates/compare.py runs/s23/gd4-fp32-suite/suite.json runs/s23/$name-fp32-suite/suite.json > runs/s23/compare-$name.txt
tail -3 runs/s23/$name-fp32-val.txt; tail -3 runs/s23/compare-$name.txt
