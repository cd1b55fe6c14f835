#!/bin/bash
# Issue 15, round 26c: probability ensembles of gds with its two specialists (fold3: distilled, real images; sparse4:
# renders), scored as score.sh scores a candidate (all of val, the 20-image suite, greyscale val), by
# runs/s31/ensemble_eval.py. The INT8 files are those score.sh exported in rounds 23-24 (/work/cand/NAME/models).
# Repository root, venv active.
set -euo pipefail
g=/work/cand/gds-50avg/models/croprow_unet_int8.onnx
f=/work/cand/fold3/models/croprow_unet_int8.onnx
s=/work/cand/sparse4/models/croprow_unet_int8.onnx
for pair in "ens-gfs:$g $f $s" "ens-fs:$f $s"; do
  name=${pair%%:*}; set -- ${pair#*:}
  out=runs/candidates/$name; e=/work/cand/$name; mkdir -p $out $e
  python runs/s31/ensemble_eval.py "$@" -- edge-eval ../shared/crdld/val --model "$1" --mode tiles --no-baseline \
    --out $e/eval-val --no-progress > /dev/null
  mkdir -p $out/eval-val && cp $e/eval-val/{metrics.json,report.md} $out/eval-val/
  python runs/s31/ensemble_eval.py "$@" -- edge-suite ../shared/crdld/val --out $out/suite --limit 20 --rendered 20 \
    --render-dir /work/data/suite-render --model "$1" --no-progress
  python runs/s31/ensemble_eval.py "$@" -- edge-eval ../shared/crdld/val --transform grey --model "$1" --mode tiles \
    --no-baseline --out $e/eval-val-grey --no-progress > $out/eval-val-grey.txt
done
python3 runs/candidates/compare.py runs/candidates/gds-50avg/suite/suite.json \
  runs/candidates/{fold3,sparse4,gdsf-50avg,ens-gfs,ens-fs}/suite/suite.json > runs/s31/compare-round26c.txt
