#!/bin/bash
# Issue 15, twenty-seventh session: one candidate exported as a shipped model is (--calib-n 200), scored on all of
# val (edge-eval) and on the full robustness suite (all 237 val images per condition, 7 rendered sets of 20), for
# comparison with the shipped gd4's full suite on the same kind of CPU (runs/s26/suite-full-gd4-s25). Tables go to
# runs/s27/suite-full-NAME (report, suite.json, plot; never the overlays), the models to /work/cand/NAME/ship-models.
#   bash runs/s27/fullsuite.sh NAME CHECKPOINT [TABLES]   (repo root, venv active; TABLES: the folder for the tables,
#   default runs/s27; the twenty-eighth session's go to runs/s28)
set -euo pipefail
name=$1; ck=$2; tables=${3:-runs/s27}; d=/work/cand/$name
edge-export "$ck" --out $d/ship-models --calib ../shared/crdld/unlabelled/image --calib-n 200 \
  --val ../shared/crdld/val --name "$name" > $d/export-report.json
edge-eval ../shared/crdld/val --model $d/ship-models/croprow_unet_int8.onnx --mode tiles --no-baseline \
  --out $d/eval-val-ship --no-progress > /dev/null
edge-suite ../shared/crdld/val --out $d/suite-full --rendered 20 --render-dir /work/data/suite-render \
  --model $d/ship-models/croprow_unet_int8.onnx --no-progress
mkdir -p $tables/suite-full-$name
cp $d/suite-full/report.md $d/suite-full/suite.json $d/suite-full/suite.png $tables/suite-full-$name/
grep unet-tiles $d/eval-val-ship/report.md | head -1 > $tables/suite-full-$name/eval-val-ship.txt
