#!/bin/bash
# Round 30 (issue 15, 2026-12-25): gdp3 (runs/gdp3/COMMAND.txt: gdq2's recipe and seed with pseudo-labels made by
# gdr1 instead of gds) scored and averaged half and half with gds (BN statistics averaged), beside its control
# gdq2 and gds in compare-round30.txt and lever-table-round30.md. Waits for the training run to end (the steps:
# runs/candidates/finetune_round.sh).
# Repository root, venv active:
#   setsid nohup bash runs/s33/round30.sh > runs/s33/round30.out 2>&1 < /dev/null &
set -euo pipefail
bash runs/candidates/finetune_round.sh gdp3 runs/s33 30 gds-50avg gdq2 gdp3 gdp3-50avg
