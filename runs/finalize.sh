#!/usr/bin/env bash
# The commands that produced the shipped model and its figures (repo root, venv active, ../shared/crdld present).
set -euo pipefail
# training (background, resumable; see runs/*/args.json for the resume history)
#   edge-train --data ../shared/crdld --out runs/edge16 --epochs N --seed 0                 (18 epochs: best.pt)
#   edge-train --data ../shared/crdld --out runs/edge16g --init runs/edge16/best.pt --grey 0.3 --lr 1e-3 \
#       --epochs 14 --seed 1                                                                 (stopped after 11: best.pt)
CK=${1:-runs/edge16g/best.pt}
edge-export "$CK" --out edge/models --calib ../shared/crdld/unlabelled/image --calib-n 200 --val ../shared/crdld/val --name croprow-unet-edge16g > runs/export-report.json
edge-eval ../shared/crdld/val --out runs/eval-val --no-progress > runs/eval-val.txt
edge-eval ../shared/crdld/val --out runs/eval-val-fp32 --model edge/models/croprow_unet_fp32.onnx --mode tiles --no-baseline --no-progress > runs/eval-val-fp32.txt
for t in grey hue+30 hue-30 dark; do
  edge-eval ../shared/crdld/val --out runs/eval-val-$t --transform $t --mode tiles --no-progress > runs/eval-val-$t.txt
done
edge-eval fixtures --out runs/eval-fixtures --no-progress > runs/eval-fixtures.txt
edge-bench --replay fixtures/ --frames 200 --json runs/bench-fixtures.json --compare paper --no-progress > runs/bench-fixtures.txt
python -m edge.rows --bench > runs/bench-rows.txt
