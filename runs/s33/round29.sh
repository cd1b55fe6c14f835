#!/bin/bash
# Round 29 (issue 15, 2026-12-25): gdr1 (runs/gdr1/COMMAND.txt: gdp1's recipe and seed on CRDLD train labels
# redrawn through one vanishing point, export/refit.py) scored, averaged half and half with gds (BN
# statistics averaged) and scored, beside its control gdp1 and the shipped gds (runs/candidates/gds-50avg) in
# compare-round29.txt and lever-table-round29.md. Waits for the training run to end. Repository root, venv active:
#   setsid nohup bash runs/s33/round29.sh > runs/s33/round29.out 2>&1 < /dev/null &
set -euo pipefail
while pgrep -f "out runs/gdr1" > /dev/null; do sleep 20; done
bash runs/candidates/score.sh gdr1 runs/gdr1/last.pt > runs/s33/score-gdr1.out 2>&1
python runs/candidates/weights_only.py runs/gdr1/last.pt /work/cand/parents/gdr1.pt
bash runs/candidates/mix.sh gdr1-50avg runs/gds-50/best.pt /work/cand/parents/gdr1.pt 0.5 0 > runs/s33/score-gdr1-50avg.out 2>&1
python3 runs/candidates/compare.py runs/candidates/gdp1/suite/suite.json \
  runs/candidates/{gdr1,gdr1-50avg}/suite/suite.json > runs/s33/compare-round29.txt
python3 runs/s32/lever_table.py gds-50avg gdp1 gdr1 gdp1-50avg gdr1-50avg > runs/s33/lever-table-round29.md
echo "$(date -u +%FT%TZ) round 29 done" >&2
