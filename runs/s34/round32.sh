#!/bin/bash
# Round 32 (issue 15, 2026-12-25): gdc1 (runs/gdc1/COMMAND.txt: gdq2's recipe with the renders labelled at the
# crops' mean leaf height) trained once round 31's last training run has ended, then scored and averaged with gds
# (runs/candidates/finetune_round.sh) beside its control gdq2, and the held-out crops for both
# (runs/s34/heldout.sh). Repository root, venv active:
#   setsid nohup bash runs/s34/round32.sh > runs/s34/round32.out 2>&1 < /dev/null &
set -euo pipefail
while pgrep -f "out runs/gd[em]1" > /dev/null || ! grep -q "gdm1 trained" runs/s34/round31.out; do sleep 20; done
bash <(grep -v '^#' runs/gdc1/COMMAND.txt)
echo "$(date -u +%FT%TZ) gdc1 trained" >&2
bash runs/candidates/finetune_round.sh gdc1 runs/s34 32 gdq2 gdc1 gdc1-50avg
bash runs/s34/heldout.sh gdc1 gdc1-50avg
