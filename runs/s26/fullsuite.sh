#!/bin/bash
# Issue 15, twenty-sixth session: the full robustness suite (all 237 val images per condition, 7 rendered sets of
# 20) of round 19's fgf-30n2048, exported as a shipped model is (--calib-n 200; this export ran at the end of the
# last session), then of the shipped gd4, one after the other on this CPU. Tables copied to runs/s26/suite-full-*.
#   bash runs/s26/fullsuite.sh   (repo root, venv active; /work/cand/fgf-30n2048/run/best.pt from runs/s25/fold_lineage.sh)
set -euo pipefail
date
edge-export /work/cand/fgf-30n2048/run/best.pt --out /work/cand/fgf-30n2048/ship-models --calib ../shared/crdld/unlabelled/image \
  --calib-n 200 --val ../shared/crdld/val --name fgf-30n2048 > /work/cand/fgf-30n2048/export-report.json
edge-suite ../shared/crdld/val --out /work/cand/fgf-30n2048/suite-full --rendered 20 --render-dir /work/data/suite-render \
  --model /work/cand/fgf-30n2048/ship-models/croprow_unet_int8.onnx --no-progress
date
edge-suite ../shared/crdld/val --out /work/cand/gd4-s25/suite-full --rendered 20 --render-dir /work/data/suite-render \
  --model edge/models/croprow_unet_int8.onnx --no-progress
date
