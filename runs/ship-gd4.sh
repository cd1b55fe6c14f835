#!/usr/bin/env bash
# Issue 15: how the shipped croprow-unet-edge16ctx4-gd4 was made from its committed parents and scored
# (2026-12-21, the 2-core AMD EPYC without VNNI; the previous model's recipe: runs/ship-wise.sh).
# Repo root, venv active (pip install -e ".[dev,train]" -e ./lab), ../shared/crdld present, and the
# pseudo-labels of runs/gen1/COMMAND.txt step 1 in /work/data/pseudo1 (deterministic: export.pseudo).
set -euo pipefail
# the parents, committed (weights only): runs/g12/best.pt (the uniform average of the render fine-tunes gen1
# and gen2, runs/ship-wise.sh step 1) and runs/dist4/final.pt (distilled from wise on CRDLD + pseudo-labels
# with views at the tiles' aspect and real-image mount warps: runs/dist4/COMMAND.txt)
# 1. weight average 0.7 g12 + 0.3 dist4, BN re-estimated on CRDLD + pseudo-labels (bit-identical to the
#    candidate gd4-30 of runs/candidates/COMMANDS.sh round 10)
edge-soup runs/g12/best.pt runs/dist4/final.pt --alpha 0.3 --out runs/gd4-30 --data ../shared/crdld \
  --extra /work/data/pseudo1 --recalib 512 \
  --note "shipped as croprow-unet-edge16ctx4-gd4: 0.7 g12 (0.35 gen1 + 0.35 gen2) + 0.3 dist4 in weight space"
# 2. export and quantise
wise=$(mktemp -d)
git show a574587:edge/models/croprow_unet_int8.onnx > "$wise/croprow_unet_int8.onnx"
git show a574587:edge/models/model_card.json > "$wise/model_card.json"
edge-export runs/gd4-30/best.pt --out edge/models --calib ../shared/crdld/unlabelled/image --calib-n 200 \
  --val ../shared/crdld/val --name croprow-unet-edge16ctx4-gd4 > runs/export-report-gd4.json
# 3. evaluation: val, fp32, its colour variants, the fixtures; the full robustness suite (all 237 val images
#    per condition, 7 rendered sets of 20 frames) beside the previous model's, both on this CPU
runs/eval_model.sh
edge-suite ../shared/crdld/val --out runs/suite-full --rendered 20 --render-dir /work/data/suite-render --no-progress
edge-suite ../shared/crdld/val --out runs/suite-full-wise --model "$wise/croprow_unet_int8.onnx" --rendered 20 \
  --render-dir /work/data/suite-render --no-progress
python3 runs/candidates/compare.py runs/suite-full-wise/suite.json runs/suite-full/suite.json > runs/suite-full-compare.txt
# 4. speed (same architecture: inference interleaved with the previous model), the bench, the closed loop
python runs/candidates/infer_ab.py "$wise/croprow_unet_int8.onnx" edge/models/croprow_unet_int8.onnx > runs/infer-ab-gd4.txt
edge-bench --replay fixtures/ --frames 200 --json runs/bench-fixtures.json --compare paper --no-progress > runs/bench-fixtures.txt || [ $? -eq 3 ]  # 3: a budget missed (this CPU's p95)
PYTHONPATH=$PWD runs/sim/ship_grid.sh gd4s30 1   # the candidate's file = this one (same sha256)
mkdir -p /tmp/eor
for s in 2 3; do   # headland r30 seed 1 came within 0.06 cm of its 3 cm limit: the curved runs' seeds 2 and 3
  printf '%s\n' "gd4s30-headland-r30-s$s --distance 60 --radius 30 --speed 1 --seed $s --headland --latency-ms 180" \
    "gd4s30-curved30-s$s --distance 100 --radius 30 --speed 1 --seed $s --latency-ms 180" > /tmp/eor/gd4-s$s
  PYTHONPATH=$PWD runs/sim/run_eor.sh /tmp/eor/gd4-s$s &
done; wait
# seeds 2 and 3 of 7 more runs (those of straight, beet-young at 1 and 2 m/s and maize at 2 m/s were stopped at
# the session's end), one run_eor.sh worker per seed
for s in 2 3; do
  for sc in rough lettuce maize; do echo "gd4s30-scen-$sc-v1-s$s --distance 100 --radius 0 --speed 1 --seed $s --scenario $sc --latency-ms 180"; done > /tmp/eor/gd4-seed$s
  echo "gd4s30-headland-r0-s$s --distance 60 --radius 0 --speed 1 --seed $s --headland --latency-ms 180" >> /tmp/eor/gd4-seed$s
  for sc in beet-late dense-weeds hard-sun; do echo "gd4s30-scen-$sc-v1-s$s --distance 100 --radius 0 --speed 1 --seed $s --scenario $sc --latency-ms 180"; done >> /tmp/eor/gd4-seed$s
  PYTHONPATH=$PWD runs/sim/run_eor.sh /tmp/eor/gd4-seed$s &
done; wait
# (2026-12-21, 21st session) seeds 2 and 3 of the last three: straight (= beet-young at 1 m/s: the same arguments, the
# default scenario, so beet-young-v1 is not run twice), beet-young and maize at 2 m/s
for s in 2 3; do
  printf '%s\n' "gd4s30-straight-s$s --distance 100 --radius 0 --speed 1 --seed $s --latency-ms 180" \
    "gd4s30-scen-beet-young-v2-s$s --distance 100 --radius 0 --speed 2 --seed $s --scenario beet-young --latency-ms 180" \
    "gd4s30-scen-maize-v2-s$s --distance 100 --radius 0 --speed 2 --seed $s --scenario maize --latency-ms 180" > /tmp/eor/gd4-rest$s
  PYTHONPATH=$PWD runs/sim/run_eor.sh /tmp/eor/gd4-rest$s &
done; wait
python runs/sim/ship_summary.py gd4s30 track > runs/sim/ship-summary-gd4.md
# 5. the card
python -m export.model_card --models edge/models --run runs/gd4-30 --eval runs/eval-val/metrics.json \
  --eval-extra "val, greyscale=runs/eval-val-grey/metrics.json" --eval-extra "val, hue +30 deg=runs/eval-val-hue+30/metrics.json" \
  --eval-extra "val, fp32 model=runs/eval-val-fp32/metrics.json" --eval-extra "rendered fixtures=runs/eval-fixtures/metrics.json" \
  --commands runs/ship-gd4.sh
