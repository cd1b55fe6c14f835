#!/bin/bash
# Issue 15, twenty-fifth session: does a larger BN sample take the draw's noise out? gd4's recipe (runs/ship-gd4.sh
# step 1: 0.7 g12 + 0.3 dist4, BN re-estimated on CRDLD train + pseudo-labels) with 2,048 views instead of 512, draws
# 0 and 1 (runs/s25/bn_recipes.sh s1, s2: the 512-view recipe with draws 1 and 2).
#   bash runs/s25/bn_views.sh SEED   (repo root, venv active; writes /work/cand/gd4-n2048s$SEED, runs/candidates/gd4-n2048s$SEED)
set -euo pipefail
s=$1; n=gd4-n2048s$s
edge-soup runs/g12/best.pt runs/dist4/final.pt --alpha 0.3 --out /work/cand/$n/run --data ../shared/crdld \
  --extra /work/data/pseudo1 --recalib 2048 --seed $s
bash runs/candidates/score.sh $n /work/cand/$n/run/best.pt
