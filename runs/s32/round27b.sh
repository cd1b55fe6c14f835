#!/bin/bash
# Round 27b (issue 15, 2026-12-25): abl-distill and abl-all (described in runs/s32/round27.sh), run by round27.sh
# once its first four runs have ended, then the start itself (runs/ctx4/best.pt) scored on this CPU as ctx4-s32:
#   setsid nohup bash runs/s32/round27b.sh > runs/s32/round27b.out 2>&1 < /dev/null &
set -uo pipefail
while pgrep -f "runs/s32/round27[.]sh" > /dev/null; do sleep 20; done
ONLY="abl-distill abl-all" bash runs/s32/round27.sh
echo "$(date -u +%FT%TZ) score ctx4-s32" >&2
nice -n 5 bash runs/candidates/score.sh ctx4-s32 runs/ctx4/best.pt > runs/s32/score-ctx4-s32.out 2>&1
echo "$(date -u +%FT%TZ) round 27b done" >&2
