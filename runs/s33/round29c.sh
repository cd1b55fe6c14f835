#!/bin/bash
# Round 29c (issue 15, 2026-12-25): the two refitted-label fine-tunes of gds averaged: gdr1 (real images only, the
# real-image gain) and gdr2 (with sparse1's renders, the rendered crops kept), half and half, BN statistics averaged
# (gdr12-50avg); and gdr2's best.pt (epoch 2, val IoU 0.2573) scored as gdr2-e2. Beside gds in compare-round29c.txt.
# Repository root, venv active:
#   setsid nohup bash runs/s33/round29c.sh > runs/s33/round29c.out 2>&1 < /dev/null &
set -euo pipefail
bash runs/candidates/mix.sh gdr12-50avg /work/cand/parents/gdr1.pt /work/cand/parents/gdr2.pt 0.5 0 > runs/s33/score-gdr12-50avg.out 2>&1
bash runs/candidates/score.sh gdr2-e2 runs/gdr2/best.pt > runs/s33/score-gdr2-e2.out 2>&1
python3 runs/candidates/compare.py runs/candidates/gds-50avg/suite/suite.json \
  runs/candidates/{gdr1,gdr2,gdr12-50avg,gdr2-e2}/suite/suite.json > runs/s33/compare-round29c.txt
python3 runs/s32/lever_table.py gds-50avg gdr1 gdr2 gdr12-50avg gdr2-e2 > runs/s33/lever-table-round29c.md
echo "$(date -u +%FT%TZ) round 29c done" >&2
