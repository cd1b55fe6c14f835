#!/bin/bash
# Score one issue-15 candidate as every round does (runs/candidates/COMMANDS.sh): INT8 export, val in colour, the
# 20-image suite, the fixtures, greyscale val and (from round 22) the row-end leak (row_end_leak.py).
#   bash runs/candidates/score.sh NAME CHECKPOINT [int8|fp32]   export CHECKPOINT, then score it
#   bash runs/candidates/score.sh NAME --onnx MODEL.onnx         score an exported model as it is (e.g. the shipped
#                                                               edge/models/croprow_unet_int8.onnx on this CPU)
# (repository root, venv active). int8 (the default, what ships) writes runs/candidates/NAME/; fp32 (a teacher's
# targets are computed in fp32) scores the exported fp32 graph into runs/candidates/NAME-fp32/. Texts, metrics and
# the suite go to the repository; the export, the fixtures' eval folder and everything that shows CRDLD images (the
# val overlays, errors.png, per_image.jsonl) go to /work/cand/NAME, which is never committed.
set -euo pipefail
usage="usage: score.sh NAME CHECKPOINT [int8|fp32] | score.sh NAME --onnx MODEL.onnx"
[ $# -ge 2 ] || { echo "score.sh: $usage" >&2; exit 2; }
name=$1; d=/work/cand/$name
if [ "$2" = --onnx ]; then
  [ $# -eq 3 ] && [ -f "$3" ] || { echo "score.sh: --onnx needs an existing .onnx file ($usage)" >&2; exit 2; }
  model=$3; out=runs/candidates/$name
else
  ck=$2; precision=${3:-int8}
  case $precision in
    int8) out=runs/candidates/$name ;;
    fp32) out=runs/candidates/$name-fp32 ;;
    *) echo "score.sh: precision must be int8 or fp32, not '$precision'" >&2; exit 2 ;;
  esac
  [ -f "$ck" ] || { echo "score.sh: no checkpoint $ck" >&2; exit 2; }
  model=$d/models/croprow_unet_$precision.onnx
  edge-export "$ck" --out $d/models --calib ../shared/crdld/unlabelled/image --val ../shared/crdld/val --val-limit 20 --name "$name"
fi
e=/work/cand/$(basename "$out")
mkdir -p "$out" $e/eval-val-extra
edge-eval ../shared/crdld/val --model "$model" --mode tiles --no-baseline --out $out/eval-val --no-progress
for f in overlays_best.png overlays_worst.png errors.png per_image.jsonl; do
  [ ! -e $out/eval-val/$f ] || mv -f $out/eval-val/$f $e/eval-val-extra/
done
edge-suite ../shared/crdld/val --out $out/suite --limit 20 --rendered 20 --render-dir /work/data/suite-render \
  --model "$model" --no-progress
edge-eval fixtures --model "$model" --mode tiles --no-baseline --out $e/eval-fixtures --no-progress > $out/eval-fixtures.txt
edge-eval ../shared/crdld/val --transform grey --model "$model" --mode tiles --no-baseline --out $e/eval-val-grey \
  --no-progress > $out/eval-val-grey.txt
# (from round 22) how much row the mask draws past a row end, on 40 held-out headland renders
python runs/candidates/row_end_leak.py --frames 40 --cache /work/data/headland-leak-40.npz "$name=$model" > $out/row-end-leak.txt
