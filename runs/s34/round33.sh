#!/bin/bash
# Round 33 (issue 15, 2026-12-25): gdmc1 (runs/gdmc1/COMMAND.txt: gdc1's recipe on CRDLD labels refitted through
# one vanishing point over their drawn extent) trained once round 32's run has trained, then scored and averaged
# with gds (runs/candidates/finetune_round.sh) beside gdq2 and gdc1, the held-out crops (runs/s34/heldout.sh) and
# the canopy-labelled rendered sets (runs/s34/canopy_eval.sh). Repository root, venv active:
#   setsid nohup bash runs/s34/round33.sh > runs/s34/round33.out 2>&1 < /dev/null &
set -euo pipefail
while ! grep -q "gdc1 trained" runs/s34/round32.out; do sleep 20; done
bash <(grep -v '^#' runs/gdmc1/COMMAND.txt)
echo "$(date -u +%FT%TZ) gdmc1 trained" >&2
while pgrep -f "round32.sh" > /dev/null; do sleep 20; done  # round 32's scoring first (one scoring job at a time)
bash runs/candidates/finetune_round.sh gdmc1 runs/s34 33 gdq2 gdc1 gdmc1 gdmc1-50avg
bash runs/s34/heldout.sh gdmc1 gdmc1-50avg
m() { echo "$1=/work/cand/$1/models/croprow_unet_int8.onnx"; }
bash runs/s34/canopy_eval.sh $(m gdc1) $(m gdc1-50avg) $(m gdmc1) $(m gdmc1-50avg) $(m gdm1) $(m gdp1) > runs/s34/canopy-eval-round33.txt
