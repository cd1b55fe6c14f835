#!/bin/bash
# Round 30 (issue 15, 2026-12-25): gdp3 (runs/gdp3/COMMAND.txt: gdq2's recipe and seed with pseudo-labels made by
# gdr1 instead of gds) scored and averaged half and half with gds (BN statistics averaged), beside its control
# gdq2 and gds in compare-round30.txt and lever-table-round30.md. Waits for the training run to end.
# Repository root, venv active:
#   setsid nohup bash runs/s33/round30.sh > runs/s33/round30.out 2>&1 < /dev/null &
set -euo pipefail
while pgrep -f "out runs/gdp3" > /dev/null; do sleep 20; done
bash runs/candidates/score.sh gdp3 runs/gdp3/last.pt > runs/s33/score-gdp3.out 2>&1
python runs/candidates/weights_only.py runs/gdp3/last.pt /work/cand/parents/gdp3.pt
bash runs/candidates/mix.sh gdp3-50avg runs/gds-50/best.pt /work/cand/parents/gdp3.pt 0.5 0 > runs/s33/score-gdp3-50avg.out 2>&1
python3 runs/candidates/compare.py runs/candidates/gds-50avg/suite/suite.json \
  runs/candidates/{gdq2,gdp3,gdp3-50avg}/suite/suite.json > runs/s33/compare-round30.txt
python3 runs/s32/lever_table.py gds-50avg gdq2 gdp3 gdp3-50avg > runs/s33/lever-table-round30.md
echo "$(date -u +%FT%TZ) round 30 done" >&2
