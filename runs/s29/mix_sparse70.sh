#!/bin/bash
# Issue 15, twenty-ninth session, round 23: round 22b's mix (runs/s28/mix_sparse.sh) with more of sparse1: 0.3 gd4
# (lifted to the fold stem) + 0.7 sparse1, BN on 2,048 views of CRDLD + pseudo-labels. sparse1 alone leads the full
# suite (real 0.706) but fails the curved headland; gds-50n2048 passes it at real 0.700. Then the first checks
# (runs/s28/first_checks.sh) and the row-end leak (in score.sh).
#   bash runs/s29/mix_sparse70.sh   (repo root, venv active; first
#   git show 1585c0c:runs/sparse1/final.pt > runs/sparse1/final.pt)
set -euo pipefail
edge-soup runs/gd4-30/best.pt runs/sparse1/final.pt --alpha 0.7 --out /work/cand/gds-70n2048/run \
  --data ../shared/crdld --extra /work/data/pseudo1 --recalib 2048
bash runs/s28/first_checks.sh gds-70n2048 /work/cand/gds-70n2048/run/best.pt
