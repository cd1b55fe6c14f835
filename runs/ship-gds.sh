#!/usr/bin/env bash
# Issue 15: how the shipped croprow-unet-edge16ctx4f-gds was made from its committed parents and scored
# (2026-12-24, twenty-ninth session, the 2-core VM; the previous model's recipe: runs/ship-gd4.sh).
# Repo root, venv active (pip install -e ".[dev,train]" -e ./lab), ../shared/crdld present, the pseudo-labels of
# runs/gen1/COMMAND.txt step 1 in /work/data/pseudo1 (deterministic: export.pseudo) and the 20-frame rendered suite
# sets in /work/data/suite-render (edge-suite renders them there on its first run).
set -euo pipefail
# the parents, committed (weights only): runs/gd4-30/best.pt (the previous shipped model, runs/ship-gd4.sh) and
# runs/sparse1/final.pt (gd4 fine-tuned through the fold stem on CRDLD + renders, including the `sparse` profile's
# young, gappy beet, + pseudo-labels: runs/sparse1/COMMAND.txt)
# 1. weight average 0.5 gd4 (lifted to the fold stem as exactly itself on the 2 x 2 block means) + 0.5 sparse1, the
#    parents' batch-norm statistics averaged (--recalib 0: no random draw; bit-identical to the candidate gds-50avg of
#    runs/candidates/COMMANDS.sh round 23, runs/s29/gds_avg.sh)
edge-soup runs/gd4-30/best.pt runs/sparse1/final.pt --alpha 0.5 --out runs/gds-50 --data ../shared/crdld \
  --extra /work/data/pseudo1 --recalib 0 \
  --note "shipped as croprow-unet-edge16ctx4f-gds: 0.5 gd4 (lifted to the fold stem) + 0.5 sparse1 in weight space, BN averaged"
# 2. export and quantise (the previous model kept aside for the comparisons)
prev=$(mktemp -d)
git show 28297bc:edge/models/croprow_unet_int8.onnx > "$prev/croprow_unet_int8.onnx"
edge-export runs/gds-50/best.pt --out edge/models --calib ../shared/crdld/unlabelled/image --calib-n 200 \
  --val ../shared/crdld/val --name croprow-unet-edge16ctx4f-gds > runs/export-report-gds.json
# 3. evaluation: val, fp32, its colour variants, the fixtures; the full robustness suite (all 237 val images per
#    condition, 7 rendered sets of 20 frames) beside the previous model's full suite on this kind of CPU
#    (runs/s26/suite-full-gd4-s25); the same INT8 file as gds-50avg's ship export (the same sha256), whose full suite
#    runs/s29/gds_avg_ship_checks.sh ran: runs/s29/suite-full-gds-50avg
runs/eval_model.sh
#    (that run: edge-suite ../shared/crdld/val --out /work/cand/gds-50avg/suite-full --rendered 20 --render-dir
#    /work/data/suite-render --model <the same file> --no-progress, by runs/s27/fullsuite.sh; its tables are copied)
test "$(sha256sum edge/models/croprow_unet_int8.onnx | cut -c1-12)" = 21d7ee3368ab   # the file the suite and the closed loop ran
mkdir -p runs/suite-full
cp runs/s29/suite-full-gds-50avg/{report.md,suite.json,suite.png} runs/suite-full/
python3 runs/candidates/compare.py runs/s26/suite-full-gd4-s25/suite.json runs/suite-full/suite.json > runs/suite-full-compare.txt
# 4. speed (inference interleaved with the previous model in one process), the quick start's bench for both models
#    one after the other, the closed loop (seeds 1-3 of the ship grid on the same file: runs/s29/gds_avg_ship_checks.sh
#    and runs/s29/gds_avg_seeds23.sh, prefix gdsa)
python runs/candidates/infer_ab.py "$prev/croprow_unet_int8.onnx" edge/models/croprow_unet_int8.onnx > runs/infer-ab-gds.txt
edge-bench --replay fixtures/ --model "$prev/croprow_unet_int8.onnx" --json runs/bench-quickstart-gd4.json --no-progress > runs/bench-quickstart-gd4.txt || [ $? -eq 3 ]
edge-bench --replay fixtures/ --json runs/bench-quickstart-gds.json --no-progress > runs/bench-quickstart-gds.txt || [ $? -eq 3 ]  # 3: a budget missed (this CPU's p95)
python runs/sim/ship_summary.py gdsa gd4s30 > runs/sim/ship-summary-gds.md
# 5. the card
python -m export.model_card --models edge/models --run runs/gds-50 --eval runs/eval-val/metrics.json \
  --eval-extra "val, greyscale=runs/eval-val-grey/metrics.json" --eval-extra "val, hue +30 deg=runs/eval-val-hue+30/metrics.json" \
  --eval-extra "val, fp32 model=runs/eval-val-fp32/metrics.json" --eval-extra "rendered fixtures=runs/eval-fixtures/metrics.json" \
  --commands runs/ship-gds.sh
