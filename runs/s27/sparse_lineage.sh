#!/bin/bash
# Issue 15, twenty-seventh session, round 21: round 20's fold-lineage soup (runs/s26/fold_lineage2.sh) with sparse1
# (runs/sparse1/COMMAND.txt: foldg2's recipe and seed with the `sparse` render profile in the extra pool) in foldg2's
# place, so each soup is its round-20 counterpart with one parent changed:
#   fgs12       = 0.5 foldg1 + 0.5 sparse1, BN on CRDLD + renders + pseudo-labels (as foldg12's)
#   fgsf-30NNN  = 0.7 fgs12 + 0.3 fold1, BN on CRDLD + pseudo-labels, 2,048 and 512 views (as fggf-30NNN)
# each scored by runs/candidates/score.sh (repo root, venv active).
#   (runs/sparse1/final.pt is in history only: git show 1585c0c:runs/sparse1/final.pt > runs/sparse1/final.pt)
#   bash runs/s27/sparse_lineage.sh [sparse1-checkpoint]   (default runs/sparse1/final.pt: the weights of its last.pt,
#   epoch 6, as foldg2's; round 21 ran it on last.pt itself)
# The fold parents runs/{fold1,foldg1}/final.pt are not in the tree; first
#   for r in fold1 foldg1; do git show ab4163f:runs/$r/final.pt > runs/$r/final.pt; done
set -euo pipefail
bash runs/s26/fold_lineage2.sh "${1:-runs/sparse1/final.pt}" fgs12 fgsf
