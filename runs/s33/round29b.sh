#!/bin/bash
# Round 29b (issue 15, 2026-12-25): gdr2 (runs/gdr2/COMMAND.txt: the refitted train labels with sparse1's renders
# and augmentation, from gds) scored, averaged half and half with gds (BN statistics averaged) and scored; its
# control gdq2 (runs/gdq2/COMMAND.txt: the same on the hand-drawn labels) trained after it and scored; all beside
# the shipped gds (runs/candidates/gds-50avg) in compare-round29b.txt and lever-table-round29b.md.
# Repository root, venv active:
#   setsid nohup bash runs/s33/round29b.sh > runs/s33/round29b.out 2>&1 < /dev/null &
set -euo pipefail
while pgrep -f "out runs/gdr2" > /dev/null; do sleep 20; done
bash -c "$(grep -v '^#' runs/gdq2/COMMAND.txt)"
bash runs/candidates/score.sh gdr2 runs/gdr2/last.pt > runs/s33/score-gdr2.out 2>&1
python runs/candidates/weights_only.py runs/gdr2/last.pt /work/cand/parents/gdr2.pt
bash runs/candidates/mix.sh gdr2-50avg runs/gds-50/best.pt /work/cand/parents/gdr2.pt 0.5 0 > runs/s33/score-gdr2-50avg.out 2>&1
python3 runs/s32/lever_table.py gds-50avg gdr2 gdr2-50avg > runs/s33/lever-table-round29b.md
sleep 5
while pgrep -f "out runs/gdq2" > /dev/null; do sleep 20; done
bash runs/candidates/score.sh gdq2 runs/gdq2/last.pt > runs/s33/score-gdq2.out 2>&1
python3 runs/candidates/compare.py runs/candidates/gds-50avg/suite/suite.json \
  runs/candidates/{gdq2,gdr2,gdr2-50avg}/suite/suite.json > runs/s33/compare-round29b.txt
python3 runs/s32/lever_table.py gds-50avg gdq2 gdr2 gdr2-50avg > runs/s33/lever-table-round29b.md
echo "$(date -u +%FT%TZ) round 29b done" >&2
