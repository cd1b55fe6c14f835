#!/bin/bash
# Issue 15, twenty-ninth session, round 23d: gds-50n2048's weights (0.5 gd4 lifted to the fold stem + 0.5 sparse1)
# with the parents' BN statistics averaged instead of re-estimated (--recalib 0). Round 18 (runs/s25/bn_recipes.sh):
# averaged statistics give gd4's weights their best val (0.752 / 0.953 / 0.973 / 0.996) and cost the rendered crops;
# gds-50n2048 leads gd4 on the rendered crops by 0.021 and is level on val, so this asks whether the trade lands it
# above gd4 on both. Then the round score (runs/candidates/score.sh).
#   bash runs/s29/gds_avg.sh   (repo root, venv active; git show 1585c0c:runs/sparse1/final.pt > runs/sparse1/final.pt)
set -euo pipefail
edge-soup runs/gd4-30/best.pt runs/sparse1/final.pt --alpha 0.5 --out /work/cand/gds-50avg/run \
  --data ../shared/crdld --extra /work/data/pseudo1 --recalib 0
bash runs/candidates/score.sh gds-50avg /work/cand/gds-50avg/run/best.pt
