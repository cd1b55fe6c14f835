#!/bin/bash
# Issue 15, twenty-fifth session: gd4's recipe (0.7 a render fine-tune + 0.3 a real-image distillation, BN
# re-estimated as runs/ship-gd4.sh does) with fold-stem parents: foldg1 (gen1's render recipe through the stem,
# runs/foldg1/COMMAND.txt) and fold1 (dist5's distillation through the stem, runs/fold1/COMMAND.txt). Scored with
# foldg1 alone, and the same average with the parents' BN statistics kept (--recalib 0, as gd4-avg).
#   bash runs/s25/fold_lineage.sh   (repo root, venv active; runs/*/final.pt: the runs' last.pt weights, run as last.pt)
# The fold parents runs/{fold1,foldg1,foldg2}/final.pt left the tree after round 20: first
#   for r in fold1 foldg1 foldg2; do git show ab4163f:runs/$r/final.pt > runs/$r/final.pt; done
set -euo pipefail
bash runs/candidates/score.sh foldg1 runs/foldg1/final.pt
edge-soup runs/foldg1/final.pt runs/fold1/final.pt --alpha 0.3 --out /work/cand/fgf-30/run --data ../shared/crdld \
  --extra /work/data/pseudo1 --recalib 512
bash runs/candidates/score.sh fgf-30 /work/cand/fgf-30/run/best.pt
edge-soup runs/foldg1/final.pt runs/fold1/final.pt --alpha 0.3 --out /work/cand/fgf-30avg/run --data ../shared/crdld \
  --recalib 0
bash runs/candidates/score.sh fgf-30avg /work/cand/fgf-30avg/run/best.pt
# and the average's re-estimation with 2,048 views (the BN draw's noise out, runs/s25/bn_recipes.sh n2048s0)
edge-soup runs/foldg1/final.pt runs/fold1/final.pt --alpha 0.3 --out /work/cand/fgf-30n2048/run --data ../shared/crdld \
  --extra /work/data/pseudo1 --recalib 2048
bash runs/candidates/score.sh fgf-30n2048 /work/cand/fgf-30n2048/run/best.pt
