#!/bin/bash
# Issue 15, twenty-sixth session, round 20: gd4's whole recipe with fold-stem parents. gd4 = 0.7 g12 + 0.3 dist4,
# g12 = 0.5 gen1 + 0.5 gen2 (two render fine-tunes); round 19's fgf-30n2048 had one render parent (foldg1). foldg2
# (runs/foldg2/COMMAND.txt: gen2's recipe through the fold stem) is the second:
#   foldg12     = 0.5 foldg1 + 0.5 foldg2, BN on CRDLD + renders + pseudo-labels (as g12's, runs/ship-wise.sh step 1)
#   fggf-30NNN  = 0.7 foldg12 + 0.3 fold1, BN on CRDLD + pseudo-labels (as gd4's), 2,048 views (round 19's best) and 512
# each scored by runs/candidates/score.sh (repo root, venv active).
#   bash runs/s26/fold_lineage2.sh [foldg2-checkpoint [AVG12 SOUP]]   (default runs/foldg2/final.pt: the weights of
#   its last.pt; AVG12 and SOUP name the outputs, default foldg12 and fggf: SOUP-30n2048, SOUP-30n512; round 21 ran
#   it with sparse1 in foldg2's place: runs/s27/sparse_lineage.sh)
# The fold parents runs/{fold1,foldg1,foldg2}/final.pt left the tree after round 20: first
#   for r in fold1 foldg1 foldg2; do git show ab4163f:runs/$r/final.pt > runs/$r/final.pt; done
set -euo pipefail
g2=${1:-runs/foldg2/final.pt}; avg=${2:-foldg12}; soup=${3:-fggf}
edge-soup runs/foldg1/final.pt "$g2" --alpha 0.5 --out /work/cand/$avg/run --data ../shared/crdld \
  --extra /work/data/render-dr1 --extra /work/data/pseudo1 --recalib 512
for n in 2048 512; do
  edge-soup /work/cand/$avg/run/best.pt runs/fold1/final.pt --alpha 0.3 --out /work/cand/$soup-30n$n/run \
    --data ../shared/crdld --extra /work/data/pseudo1 --recalib $n
  bash runs/candidates/score.sh $soup-30n$n /work/cand/$soup-30n$n/run/best.pt
done
