#!/bin/bash
# Round 29e (issue 15, 2026-12-25): the real-image specialist gdr1 (refitted labels, no renders: val 0.760) and the
# rendered-crop specialist gdq2 (gdr2's control on the hand labels: rendered 0.849) averaged half and half, BN
# statistics averaged (gdr1q2-50avg); then that soup with gdr2 at a third (gdr1q2r2-avg: the three fine-tunes of gds
# in equal parts). Beside gds in compare-round29e.txt. Repository root, venv active:
#   setsid nohup bash runs/s33/round29e.sh > runs/s33/round29e.out 2>&1 < /dev/null &
set -euo pipefail
python runs/candidates/weights_only.py runs/gdq2/last.pt /work/cand/parents/gdq2.pt
bash runs/candidates/mix.sh gdr1q2-50avg /work/cand/parents/gdr1.pt /work/cand/parents/gdq2.pt 0.5 0 > runs/s33/score-gdr1q2-50avg.out 2>&1
bash runs/candidates/mix.sh gdr1q2r2-avg /work/cand/gdr1q2-50avg/run/best.pt /work/cand/parents/gdr2.pt 0.3333 0 \
  > runs/s33/score-gdr1q2r2-avg.out 2>&1
python3 runs/candidates/compare.py runs/candidates/gds-50avg/suite/suite.json \
  runs/candidates/{gdr1,gdq2,gdr1q2-50avg,gdr1q2r2-avg}/suite/suite.json > runs/s33/compare-round29e.txt
python3 runs/s32/lever_table.py gds-50avg gdr1 gdq2 gdr2 gdr1q2-50avg gdr1q2r2-avg > runs/s33/lever-table-round29e.md
echo "$(date -u +%FT%TZ) round 29e done" >&2
