#!/usr/bin/env bash
# Since 2026-12-15 the shipped model (croprow-unet-edge16ctx4-wise) and its headline figures are made by
# runs/ship-wise.sh from runs/ctx4/best.pt and its fine-tunes; this script remains the record of how ctx4 was made.
# The commands that produced the previous shipped model (croprow-unet-edge16ctx4) and its figures (repo root, venv active, ../shared/crdld present).
# Run as a whole (about 50 min on 2 cores, 35 of them the closed-loop runs) it remakes every file named below.
set -euo pipefail
# training (background, resumable; see runs/*/args.json for the resume history). Only runs/ctx4/best.pt (the
# shipped model's checkpoint, saved without optimiser state) is in the tree; the parents' checkpoints are in git
# history: git show 2e89f48:runs/<run>/best.pt > runs/<run>/best.pt
#   edge-train --data ../shared/crdld --out runs/edge16 --epochs N --seed 0                 (18 epochs: best.pt)
#   edge-train --data ../shared/crdld --out runs/edge16g --init runs/edge16/best.pt --grey 0.3 --lr 1e-3 \
#       --epochs 14 --seed 1                                                                 (stopped after 11: best.pt)
#   edge-train --data ../shared/crdld --out runs/ctx16 --spec edge-ctx --init runs/edge16g/best.pt --grey 0.3 --lr 1e-3 \
#       --epochs 12 --seed 1, then the same with --epochs 20 (resumed after 12)                     (best.pt: epoch 14)
#   edge-train --data ../shared/crdld --out runs/ctx16b --spec edge-ctx --init runs/ctx16/best.pt --grey 0.3 --lr 3e-4 \
#       --epochs 8 --seed 2                                                                      (best.pt: epoch 8)
#   edge-train --data ../shared/crdld --out runs/ctx4 --spec edge-ctx4 --init runs/ctx16b/best.pt --grey 0.3 --lr 5e-4 \
#       --epochs 12 --seed 4                                                                     (best.pt: epoch 9, shipped)
RUN=runs/ctx4
NAME=croprow-unet-edge16ctx4
edge-export $RUN/best.pt --out edge/models --calib ../shared/crdld/unlabelled/image --calib-n 200 --val ../shared/crdld/val --name $NAME > runs/export-report.json
runs/eval_model.sh   # val, fp32, grey / hue+30 / hue-30 / dark, fixtures
edge-bench --replay fixtures/ --frames 200 --json runs/bench-fixtures.json --compare paper --no-progress > runs/bench-fixtures.txt
python -m edge.rows --bench > runs/bench-rows.txt
python runs/rows_fit_band_timing.py > runs/rows-fit-band-timing.txt
# evidence beside the tables (README "Accuracy"): training images, earlier models, the rows stage's settings
edge-eval ../shared/crdld/train --limit 200 --mode tiles --no-baseline --out runs/eval-train200 --no-progress > runs/eval-train200.txt
CROPROW__ROWS__VANISHING_POINT=false edge-eval ../shared/crdld/val --mode tiles --no-baseline --out runs/eval-val-novp --no-progress > runs/eval-val-novp.txt
CROPROW__ROWS__THRESHOLD_SHARE=1 CROPROW__ROWS__FIT_TOL_FRAC=0.03 edge-eval ../shared/crdld/val --mode tiles --no-baseline \
  --out runs/eval-val-oldrows --no-progress > runs/eval-val-oldrows.txt                       # the rows settings before the retune
for old in edge16:009c75f:edge16 edge16ctx:423b257:edge16ctx-newrows; do                    # the first run's model; the previous default
  IFS=: read -r m c out <<< "$old"; mkdir -p /tmp/$m
  git show $c:edge/models/croprow_unet_int8.onnx > /tmp/$m/croprow_unet_int8.onnx; git show $c:edge/models/model_card.json > /tmp/$m/model_card.json
  edge-eval ../shared/crdld/val --model /tmp/$m/croprow_unet_int8.onnx --mode tiles --no-baseline --out runs/eval-val-$out --no-progress > runs/eval-val-$out.txt
done
edge-eval fixtures --model /tmp/edge16ctx/croprow_unet_int8.onnx --mode tiles --no-baseline --out runs/eval-fixtures-edge16ctx-newrows --no-progress > runs/eval-fixtures-edge16ctx-newrows.txt
# the previous default's latency beside the shipped model's, back to back on the same machine
edge-bench --replay fixtures/ --frames 200 --model /tmp/edge16ctx/croprow_unet_int8.onnx --json runs/bench-fixtures-edge16ctx-rerun.json --no-progress > runs/bench-fixtures-edge16ctx-rerun.txt
edge-bench --replay fixtures/ --frames 200 --json runs/bench-fixtures-rerun.json --no-progress > runs/bench-fixtures-rerun.txt
edge-eval ../shared/crdld/val --model /tmp/edge16/croprow_unet_int8.onnx --transform grey --mode tiles --no-baseline --out runs/eval-val-grey-edge16 --no-progress > runs/eval-val-grey-edge16.txt
python runs/crda_breakdown.py ../shared/crdld/val > runs/crda-breakdown.txt
python runs/rows_sensitivity.py ../shared/crdld/val ../shared/crdld/train --limit 240 > runs/rows-sensitivity.txt
# the grid that chose threshold_share 0.8 (0.4 at the model threshold 0.5) and fit_tol_frac 0.05 on the train images, made with ctx16b
git show 2e89f48:runs/ctx16b/best.pt > /tmp/ctx16b-best.pt
edge-export /tmp/ctx16b-best.pt --out /tmp/ctx16b --calib ../shared/crdld/unlabelled/image --calib-n 200 --val ../shared/crdld/val --val-limit 8 > /dev/null
python runs/rows_sensitivity.py ../shared/crdld/val ../shared/crdld/train --limit 240 --model /tmp/ctx16b/croprow_unet_int8.onnx --grid > runs/rows-grid-ctx16b.txt
# once, independent of the shipped model (outputs committed; the commit they ran at is given):
#   runs/ablation/run.sh                                                                     (loss ablation, from scratch)
#   the previous defaults' figures runs/*-edge16g* and runs/*-edge16ctx*: this script at c2d94cf and 423b257
#   python runs/rows_sensitivity.py ../shared/crdld/val --model /tmp/prev/croprow_unet_int8.onnx --average /tmp/wide24/croprow_unet_int8.onnx \
#     > runs/rows-sensitivity-prev-avg.txt                     (row settings of 423b257 and before; /tmp/prev from c2d94cf, /tmp/wide24 from runs/wide24)
runs/sim/run_all.sh
python -m export.model_card --models edge/models --run $RUN --eval runs/eval-val/metrics.json \
  --eval-extra "val, greyscale=runs/eval-val-grey/metrics.json" --eval-extra "val, hue +30 deg=runs/eval-val-hue+30/metrics.json" \
  --eval-extra "val, fp32 model=runs/eval-val-fp32/metrics.json" --eval-extra "rendered fixtures=runs/eval-fixtures/metrics.json" \
  --commands runs/finalize.sh
