#!/bin/bash
# Round 29d (issue 15, 2026-12-25): the refitted train labels as one more lever of round 27's one-at-a-time table
# (runs/s32/round27.sh): abl-refit is abl-base exactly (from runs/ctx4/best.pt, CRDLD only, edge-ctx4, 3 epochs,
# lr 3e-4, 30 % greyscale views, seed 80) with CRDLD's train labels redrawn through one vanishing point
# (/work/data/crdld-refit, export/refit.py); its control is abl-base. Waits for rounds 29b and 29c.
# Repository root, venv active:
#   setsid nohup bash runs/s33/round29d.sh > runs/s33/round29d.out 2>&1 < /dev/null &
set -euo pipefail
while pgrep -f "round29[bc].sh" > /dev/null; do sleep 20; done
mkdir -p runs/abl-refit
echo "$(date -u +%FT%TZ) train abl-refit" >&2
nice -n 5 edge-train --data /work/data/crdld-refit --spec edge-ctx4 --init runs/ctx4/best.pt --epochs 3 --batch 8 \
  --lr 3e-4 --loss bce_dice --pos-weight 3.0 --grey 0.3 --seed 80 --threads 2 --no-progress --out runs/abl-refit \
  --note "round 27 ablation (round 29d): train labels refitted through one vanishing point" >> runs/abl-refit/train.out 2>&1
echo "$(date -u +%FT%TZ) score abl-refit" >&2
nice -n 5 bash runs/candidates/score.sh abl-refit runs/abl-refit/last.pt > runs/s33/score-abl-refit.out 2>&1
python3 runs/candidates/compare.py runs/candidates/abl-base/suite/suite.json runs/candidates/abl-refit/suite/suite.json \
  > runs/s33/compare-round29d.txt
python3 runs/s32/lever_table.py abl-base abl-render abl-pseudo abl-aug abl-distill abl-all abl-refit ctx4-s32 \
  > runs/s33/lever-table-round29d.md
echo "$(date -u +%FT%TZ) round 29d done" >&2
