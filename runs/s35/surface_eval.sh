#!/bin/bash
# The suite's rendered sets and held-out crops on a real field's surface (round 35): the same 20 frames of each as
# edge-suite's (seed 20261215), every frame re-toned (export.retone --share 1.0) from CRDLD *val* images (the
# training renders take theirs from train), made once by
#   for p in maize lettuce beet-late wide-canopy narrow-rows dense-weeds other-cameras onion brassica; do
#     python -m export.retone --data /work/data/suite-render/$p-20261215-20 --ref ../shared/crdld/val \
#       --out /work/data/suite-tone/$p --share 1.0 --seed 20261215; done
# then, per model, edge-eval's CRDA on each set and the mean over the 7 rendered sets (the held-out crops apart);
# the first model's run gives the classical baseline's row too.
#   bash runs/s35/surface_eval.sh NAME=MODEL.onnx ...      (repository root, venv active)
set -euo pipefail
sets="maize lettuce beet-late wide-canopy narrow-rows dense-weeds other-cameras onion brassica"
for p in $sets; do
  [ -d /work/data/suite-tone/$p ] || python -m export.retone --data /work/data/suite-render/$p-20261215-20 \
    --ref ../shared/crdld/val --out /work/data/suite-tone/$p --share 1.0 --seed 20261215 --no-progress > /dev/null
done
echo "model $sets rendered-mean"
first=1
for nm in "$@"; do
  n=${nm%%=*} m=${nm#*=} line="" base="" vals=() bvals=()
  for p in $sets; do
    out=$(edge-eval /work/data/suite-tone/$p --model "$m" --mode tiles $([ $first = 1 ] || echo --no-baseline) \
          --out /tmp/surface-eval-$n --no-progress 2>/dev/null | grep -A5 "### all")
    v=$(echo "$out" | grep "^| unet" | awk -F'|' '{gsub(/ /, "", $8); print $8}')
    line="$line $v"; vals+=("$v")
    if [ $first = 1 ]; then
      b=$(echo "$out" | grep "^| exg" | awk -F'|' '{gsub(/ /, "", $8); print $8}'); base="$base $b"; bvals+=("$b")
    fi
  done
  mean=$(python3 -c "import sys; v=[float(x) for x in sys.argv[1:8]]; print(f'{sum(v)/len(v):.3f}')" "${vals[@]}")
  echo "$n$line $mean"
  if [ $first = 1 ]; then
    bmean=$(python3 -c "import sys; v=[float(x) for x in sys.argv[1:8]]; print(f'{sum(v)/len(v):.3f}')" "${bvals[@]}")
    echo "exg-otsu-hough$base $bmean"
  fi
  first=0
done
