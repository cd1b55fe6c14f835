#!/bin/bash
# Round 35 (issue 15, 2026-12-25): the shipped recipe on renders re-toned from real frames (export.retone). Trains
# sparset1 (runs/sparset1/COMMAND.txt), scores it, keeps its weights, makes gdst-50avg = 0.5 gd4 + 0.5 sparset1 (BN
# averaged, as gds = 0.5 gd4 + 0.5 sparse1) and scores it, then the held-out crops and the rendered sets on real soil
# (runs/s35/surface_eval.sh, with past candidates), beside the shipped gds (gds-50avg). Repository root, venv active:
#   setsid nohup bash runs/s35/round35.sh > runs/s35/round35.out 2>&1 < /dev/null &
set -euo pipefail
bash <(grep -v '^#' runs/sparset1/COMMAND.txt)
echo "$(date -u +%FT%TZ) sparset1 trained" >&2
bash runs/candidates/score.sh sparset1 runs/sparset1/last.pt > runs/s35/score-sparset1.out 2>&1
python runs/candidates/weights_only.py runs/sparset1/last.pt /work/cand/parents/sparset1.pt
bash runs/candidates/mix.sh gdst-50avg runs/gd4-30/best.pt /work/cand/parents/sparset1.pt 0.5 0 > runs/s35/score-gdst-50avg.out 2>&1
python3 runs/candidates/compare.py runs/candidates/{gds-50avg,sparse1,sparset1,gdst-50avg}/suite/suite.json > runs/s35/compare-round35.txt
bash runs/s34/heldout.sh sparset1 gdst-50avg
python3 runs/s32/lever_table.py gds-50avg sparset1 gdst-50avg > runs/s35/lever-table-round35.md
m() { echo "$1=/work/cand/$1/models/croprow_unet_int8.onnx"; }
bash runs/s35/surface_eval.sh $(m sparset1) sparse1=/work/cand/sparse1/ship-models/croprow_unet_int8.onnx \
  $(m gdst-50avg) $(m gdm1) $(m fold3) $(m gdp1) > runs/s35/surface-eval-round35.txt
echo "$(date -u +%FT%TZ) round 35 done" >&2
