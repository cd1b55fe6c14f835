#!/bin/bash
# Round 28 (issue 15, 2026-12-25): gdp1 (runs/gdp1/COMMAND.txt: the shipped gds fine-tuned on CRDLD + pseudo-labels
# only, round 27's best real-image lever) scored, averaged half and half with gds (BN statistics averaged) and
# scored, both beside gds (runs/candidates/gds-50avg, the shipped model's own scoring) in compare-round28.txt.
# Waits for the training run to end. Repository root, venv active:
#   setsid nohup bash runs/s32/round28.sh > runs/s32/round28.out 2>&1 < /dev/null &
set -euo pipefail
while pgrep -f "out runs/gdp1" > /dev/null; do sleep 20; done
bash runs/candidates/score.sh gdp1 runs/gdp1/last.pt > runs/s32/score-gdp1.out 2>&1
python runs/candidates/weights_only.py runs/gdp1/last.pt /work/cand/parents/gdp1.pt
bash runs/candidates/mix.sh gdp1-50avg runs/gds-50/best.pt /work/cand/parents/gdp1.pt 0.5 0 > runs/s32/score-gdp1-50avg.out 2>&1
python3 runs/candidates/compare.py runs/candidates/gds-50avg/suite/suite.json \
  runs/candidates/{gdp1,gdp1-50avg}/suite/suite.json > runs/s32/compare-round28.txt
python3 runs/s32/lever_table.py gds-50avg gdp1 gdp1-50avg > runs/s32/lever-table-round28.md
echo "$(date -u +%FT%TZ) round 28 done" >&2
