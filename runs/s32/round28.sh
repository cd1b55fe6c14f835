#!/bin/bash
# Round 28 (issue 15, 2026-12-25): gdp1 (runs/gdp1/COMMAND.txt: the shipped gds fine-tuned on CRDLD + pseudo-labels
# only, round 27's best real-image lever) scored, averaged half and half with gds (BN statistics averaged) and
# scored, both beside gds (runs/candidates/gds-50avg, the shipped model's own scoring) in compare-round28.txt.
# Waits for the training run to end (the steps: runs/candidates/finetune_round.sh). Repository root, venv active:
#   setsid nohup bash runs/s32/round28.sh > runs/s32/round28.out 2>&1 < /dev/null &
set -euo pipefail
bash runs/candidates/finetune_round.sh gdp1 runs/s32 28 gds-50avg gdp1 gdp1-50avg
