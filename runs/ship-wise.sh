#!/usr/bin/env bash
# Issue 15: how the shipped croprow-unet-edge16ctx4-wise was made from its committed parents and scored.
# Repo root, venv active (pip install -e ".[dev,train]" -e ./lab), ../shared/crdld present, and the extra
# training data of runs/gen1/COMMAND.txt step 1 in /work/data (deterministic: edge-render-set, export.pseudo).
set -euo pipefail
# the parents, committed (weights only): runs/ctx4/best.pt (the previous shipped model, CRDLD only),
# runs/gen1/final.pt and runs/gen2/final.pt (its fine-tunes on CRDLD + renders + pseudo-labels + mount,
# hard-sun and camera augmentation: runs/gen1/COMMAND.txt, runs/gen2/COMMAND.txt)
# 1. uniform average of the two fine-tunes, BN re-estimated on their data
edge-soup runs/gen1/final.pt runs/gen2/final.pt --alpha 0.5 --out runs/g12 --data ../shared/crdld \
  --extra /work/data/render-dr1 --extra /work/data/pseudo1 --recalib 512 \
  --note "uniform average of the issue-15 fine-tunes gen1 and gen2"
# 2. WiSE-FT: half the CRDLD model, half the fine-tunes' average, BN re-estimated on CRDLD + pseudo-labels
edge-soup runs/ctx4/best.pt runs/g12/best.pt --alpha 0.5 --out runs/wise --data ../shared/crdld \
  --extra /work/data/pseudo1 --recalib 512 \
  --note "shipped as croprow-unet-edge16ctx4-wise: 0.5 ctx4 + 0.25 gen1 + 0.25 gen2 in weight space"
# 3. export and quantise
edge-export runs/wise/best.pt --out edge/models --calib ../shared/crdld/unlabelled/image --calib-n 200 \
  --val ../shared/crdld/val --name croprow-unet-edge16ctx4-wise > runs/export-report.json
# 4. evaluation: val, its colour variants, the fixtures, the full robustness suite (all 237 val images per
#    condition, 7 rendered sets of 20 frames), the previous model's suite beside it
runs/eval_model.sh   # val, fp32, grey / hue+30 / hue-30 / dark, fixtures
edge-suite ../shared/crdld/val --out runs/suite-full --rendered 20 --render-dir /work/data/suite-render --no-progress
git show 31e1a07:edge/models/croprow_unet_int8.onnx > /tmp/ctx4.onnx; git show 31e1a07:edge/models/model_card.json > /tmp/model_card.json
edge-suite ../shared/crdld/val --out runs/suite-full-ctx4 --model /tmp/ctx4.onnx --rendered 20 --render-dir /work/data/suite-render --no-progress
python3 runs/candidates/compare.py runs/suite-full-ctx4/suite.json runs/suite-full/suite.json > runs/suite-full-compare.txt
# 5. speed (same architecture: inference interleaved with the previous model) and the closed loop
python runs/candidates/infer_ab.py /tmp/ctx4.onnx edge/models/croprow_unet_int8.onnx > runs/infer-ab-wise.txt
edge-bench --replay fixtures/ --frames 200 --json runs/bench-fixtures.json --compare paper --no-progress > runs/bench-fixtures.txt
runs/sim/ship_grid.sh
# 6. the card
python -m export.model_card --models edge/models --run runs/wise --eval runs/eval-val/metrics.json \
  --eval-extra "val, greyscale=runs/eval-val-grey/metrics.json" --eval-extra "val, hue +30 deg=runs/eval-val-hue+30/metrics.json" \
  --eval-extra "val, fp32 model=runs/eval-val-fp32/metrics.json" --eval-extra "rendered fixtures=runs/eval-fixtures/metrics.json" \
  --commands runs/ship-wise.sh
