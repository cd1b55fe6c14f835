#!/bin/bash
# The suite's rendered sets and held-out crops with their rows labelled at the crops' mean leaf height (round 32):
# the same 20 frames of each as edge-suite's (seed 20261215), new labels only, made once by
#   for p in maize lettuce beet-late wide-canopy narrow-rows dense-weeds other-cameras onion brassica; do
#     edge-render-set --out /work/data/suite-canopy/$p --profile $p --seed 20261215 --label-height canopy \
#       --labels-from /work/data/suite-render/$p-20261215-20; done
# then, per model, edge-eval's CRDA on each set and the mean over the 7 rendered sets (the held-out crops apart).
#   bash runs/s34/canopy_eval.sh NAME=MODEL.onnx ...      (repository root, venv active)
set -euo pipefail
sets="maize lettuce beet-late wide-canopy narrow-rows dense-weeds other-cameras onion brassica"
for p in $sets; do
  [ -d /work/data/suite-canopy/$p ] || edge-render-set --out /work/data/suite-canopy/$p --profile $p --seed 20261215 \
    --label-height canopy --labels-from /work/data/suite-render/$p-20261215-20 > /dev/null
done
echo "model $sets rendered-mean"
for nm in "$@"; do
  n=${nm%%=*} m=${nm#*=} line="" vals=()
  for p in $sets; do
    v=$(edge-eval /work/data/suite-canopy/$p --model "$m" --mode tiles --no-baseline --out /tmp/canopy-eval-$n \
        --no-progress 2>/dev/null | grep -A4 "### all" | grep "^| unet" | awk -F'|' '{gsub(/ /, "", $8); print $8}')
    line="$line $v"; vals+=("$v")
  done
  mean=$(python3 -c "import sys; v=[float(x) for x in sys.argv[1:8]]; print(f'{sum(v)/len(v):.3f}')" "${vals[@]}")
  echo "$n$line $mean"
done
