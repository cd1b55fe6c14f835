#!/bin/bash
# Round 31 (issue 15, 2026-12-25): round 29's refit split in its two halves. gde1 (labels drawn out to the image
# border on their own lines) and gdm1 (labels through one vanishing point over their drawn extent), each in
# gdr1's recipe and seed (runs/gde1/COMMAND.txt, runs/gdm1/COMMAND.txt), trained one after the other, then each
# scored and averaged with gds (runs/candidates/finetune_round.sh), beside gdp1 (hand labels) and gdr1 (both
# halves) in compare-round31*.txt and lever-table-round31*.md. Repository root, venv active:
#   setsid nohup bash runs/s34/round31.sh > runs/s34/round31.out 2>&1 < /dev/null &
set -euo pipefail
for run in gde1 gdm1; do
  bash <(grep -v '^#' "runs/$run/COMMAND.txt")
  echo "$(date -u +%FT%TZ) $run trained" >&2
done
bash runs/candidates/finetune_round.sh gde1 runs/s34 31a gdp1 gdr1 gde1 gde1-50avg
bash runs/candidates/finetune_round.sh gdm1 runs/s34 31b gdp1 gdr1 gdm1 gdm1-50avg
