#!/bin/bash
# Round 27b (issue 15, 2026-12-25): abl-distill and abl-all (described in runs/s32/round27.sh), run by round27.sh
# once its first four runs have ended:
#   setsid nohup bash runs/s32/round27b.sh > runs/s32/round27b.out 2>&1 < /dev/null &
set -uo pipefail
while pgrep -f "runs/s32/round27[.]sh" > /dev/null; do sleep 20; done
ONLY="abl-distill abl-all" bash runs/s32/round27.sh
