#!/bin/bash
# Issue 15, twenty-eighth session: the first checks of a candidate, cheapest that can rule it out first: the
# 20-image round score (runs/candidates/score.sh), then its ship export (--calib-n 200, as runs/ship-gd4.sh) through
# the closed-loop run sparse1 failed, the curved headland of seed 1 (headland-r30-s1: radius 30 m, rows ending after
# 60 m; limits by runs/sim/eor_check.py, logged to runs/sim/eor-runs.log).
#   bash runs/s28/first_checks.sh NAME CHECKPOINT   (repo root, venv active)
set -euo pipefail
name=$1; ck=$2; d=/work/cand/$name
bash runs/candidates/score.sh "$name" "$ck"
edge-export "$ck" --out $d/ship-models --calib ../shared/crdld/unlabelled/image --calib-n 200 \
  --val ../shared/crdld/val --name "$name" > $d/export-report.json
mkdir -p /tmp/eor
echo "$name-headland-r30-s1 --distance 60 --radius 30 --speed 1 --seed 1 --headland --latency-ms 180 --model $d/ship-models/croprow_unet_int8.onnx" > /tmp/eor/$name-first
PYTHONPATH=$PWD runs/sim/run_eor.sh /tmp/eor/$name-first
grep "^$name-headland-r30-s1 " runs/sim/eor-runs.log | tail -1 | sed 's/ edge-sim .* :: / :: /'
