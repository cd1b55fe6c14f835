#!/usr/bin/env bash
# The commands that produced the shipped model and its figures (repo root, venv active, ../shared/crdld present).
set -euo pipefail
# training (background, resumable; see runs/*/args.json for the resume history)
#   edge-train --data ../shared/crdld --out runs/edge16 --epochs N --seed 0                 (18 epochs: best.pt)
#   edge-train --data ../shared/crdld --out runs/edge16g --init runs/edge16/best.pt --grey 0.3 --lr 1e-3 \
#       --epochs 14 --seed 1                                                                 (stopped after 11: best.pt)
#   edge-train --data ../shared/crdld --out runs/ctx16 --spec edge-ctx --init runs/edge16g/best.pt --grey 0.3 --lr 1e-3 \
#       --epochs 12 --seed 1, then the same with --epochs 20 (resumed after 12)                     (best.pt: epoch 14)
CK=${1:-runs/ctx16/best.pt}
edge-export "$CK" --out edge/models --calib ../shared/crdld/unlabelled/image --calib-n 200 --val ../shared/crdld/val --name croprow-unet-edge16ctx > runs/export-report.json
edge-eval ../shared/crdld/val --out runs/eval-val --no-progress > runs/eval-val.txt
edge-eval ../shared/crdld/val --out runs/eval-val-fp32 --model edge/models/croprow_unet_fp32.onnx --mode tiles --no-baseline --no-progress > runs/eval-val-fp32.txt
for t in grey hue+30 hue-30 dark; do
  edge-eval ../shared/crdld/val --out runs/eval-val-$t --transform $t --mode tiles --no-progress > runs/eval-val-$t.txt
done
edge-eval fixtures --out runs/eval-fixtures --no-progress > runs/eval-fixtures.txt
edge-bench --replay fixtures/ --frames 200 --json runs/bench-fixtures.json --compare paper --no-progress > runs/bench-fixtures.txt
python -m edge.rows --bench > runs/bench-rows.txt
# evidence beside the tables (README "Accuracy"): training images, the first run's model, no vanishing point
edge-eval ../shared/crdld/train --limit 200 --mode tiles --no-baseline --out runs/eval-train200 --no-progress > runs/eval-train200.txt
mkdir -p /tmp/old && git show 009c75f:edge/models/croprow_unet_int8.onnx > /tmp/old/croprow_unet_int8.onnx   # the first run's model
git show 009c75f:edge/models/model_card.json > /tmp/old/model_card.json
edge-eval ../shared/crdld/val --model /tmp/old/croprow_unet_int8.onnx --mode tiles --no-baseline --out runs/eval-val-edge16 --no-progress > runs/eval-val-edge16.txt
edge-eval ../shared/crdld/val --model /tmp/old/croprow_unet_int8.onnx --transform grey --mode tiles --no-baseline --out runs/eval-val-grey-edge16 --no-progress > runs/eval-val-grey-edge16.txt
CROPROW__ROWS__VANISHING_POINT=false edge-eval ../shared/crdld/val --mode tiles --no-baseline --out runs/eval-val-novp --no-progress > runs/eval-val-novp.txt
# the previous model's figures (runs/*-edge16g*) are this script's outputs at commit c2d94cf, when it was the default
python runs/crda_breakdown.py ../shared/crdld/val > runs/crda-breakdown.txt
python runs/rows_sensitivity.py ../shared/crdld/val ../shared/crdld/train --limit 240 > runs/rows-sensitivity.txt
mkdir -p /tmp/prev && git show c2d94cf:edge/models/croprow_unet_int8.onnx > /tmp/prev/croprow_unet_int8.onnx   # the previous model
edge-export runs/wide24/best.pt --out /tmp/wide24 --calib ../shared/crdld/unlabelled/image --calib-n 64 --val ../shared/crdld/val --val-limit 4 > /dev/null
python runs/rows_sensitivity.py ../shared/crdld/val --model /tmp/prev/croprow_unet_int8.onnx --average /tmp/wide24/croprow_unet_int8.onnx > runs/rows-sensitivity-prev-avg.txt
runs/ablation/run.sh
runs/sim/run_all.sh
python -m export.model_card --models edge/models --run runs/ctx16 --eval runs/eval-val/metrics.json \
  --eval-extra "val, greyscale=runs/eval-val-grey/metrics.json" --eval-extra "val, hue +30 deg=runs/eval-val-hue+30/metrics.json" \
  --eval-extra "val, fp32 model=runs/eval-val-fp32/metrics.json" --eval-extra "rendered fixtures=runs/eval-fixtures/metrics.json" \
  --commands runs/finalize.sh
