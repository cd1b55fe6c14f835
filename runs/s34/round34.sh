#!/bin/bash
# Round 34 (issue 15, 2026-12-25): the shipped recipe on gdm1's labels. Trains sparsem1 (runs/sparsem1/COMMAND.txt),
# scores it, keeps its weights, makes gdsm-50avg = 0.5 gd4 + 0.5 sparsem1 (BN averaged, as gds = 0.5 gd4 + 0.5
# sparse1) and scores it, then the held-out crops and the canopy-labelled rendered sets for both, beside the shipped
# gds (gds-50avg). Repository root, venv active:
#   setsid nohup bash runs/s34/round34.sh > runs/s34/round34.out 2>&1 < /dev/null &
set -euo pipefail
bash <(grep -v '^#' runs/sparsem1/COMMAND.txt)
echo "$(date -u +%FT%TZ) sparsem1 trained" >&2
bash runs/candidates/score.sh sparsem1 runs/sparsem1/last.pt > runs/s34/score-sparsem1.out 2>&1
python runs/candidates/weights_only.py runs/sparsem1/last.pt /work/cand/parents/sparsem1.pt
bash runs/candidates/mix.sh gdsm-50avg runs/gd4-30/best.pt /work/cand/parents/sparsem1.pt 0.5 0 > runs/s34/score-gdsm-50avg.out 2>&1
python3 runs/candidates/compare.py runs/candidates/{gds-50avg,sparsem1,gdsm-50avg}/suite/suite.json > runs/s34/compare-round34.txt
bash runs/s34/heldout.sh sparsem1 gdsm-50avg
python3 runs/s32/lever_table.py gds-50avg sparsem1 gdsm-50avg > runs/s34/lever-table-round34.md
m() { echo "$1=/work/cand/$1/models/croprow_unet_int8.onnx"; }
bash runs/s34/canopy_eval.sh $(m sparsem1) $(m gdsm-50avg) > runs/s34/canopy-eval-round34.txt
echo "$(date -u +%FT%TZ) round 34 done" >&2
