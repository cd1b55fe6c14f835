#!/bin/bash
# Issue 15, twenty-fifth session: is the greyscale-val drop of the weight averages (gf-30 0.547 against 0.581 for gd4
# and 0.605 for fold1) the BN re-estimation's? gf-30 (0.7 gd4 lifted to the fold stem + 0.3 fold1) remade with the
# BN statistics kept averaged (--recalib 0) and re-estimated on more greyscale views (--grey 0.5); each exported INT8
# as score.sh does and scored on val in colour and in greyscale.
#   bash runs/s25/soup_bn.sh VARIANT   (repo root, venv active; runs/fold1/final.pt: fold1's last.pt weights, run as last.pt)
# The fold parents runs/{fold1,foldg1,foldg2}/final.pt left the tree after round 20: first
#   for r in fold1 foldg1 foldg2; do git show ab4163f:runs/$r/final.pt > runs/$r/final.pt; done
set -euo pipefail
v=$1; d=/work/cand/gf-bn-$v; out=runs/s25/gf-bn-$v
case $v in
  avg) opts="--recalib 0" ;;
  grey50) opts="--recalib 512 --grey 0.5" ;;
  *) echo "soup_bn.sh: unknown variant '$v' (avg, grey50)" >&2; exit 2 ;;
esac
edge-soup runs/gd4-30/best.pt runs/fold1/final.pt --alpha 0.3 --out $d/run --data ../shared/crdld --extra /work/data/pseudo1 $opts
edge-export $d/run/best.pt --out $d/models --calib ../shared/crdld/unlabelled/image --val ../shared/crdld/val --val-limit 20 --name gf-bn-$v
mkdir -p $out
edge-eval ../shared/crdld/val --model $d/models/croprow_unet_int8.onnx --mode tiles --no-baseline --out $d/eval-val --no-progress > $out/eval-val.txt
edge-eval ../shared/crdld/val --transform grey --model $d/models/croprow_unet_int8.onnx --mode tiles --no-baseline --out $d/eval-val-grey --no-progress > $out/eval-val-grey.txt
