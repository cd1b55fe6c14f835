#!/bin/bash
# Issue 15, thirtieth session, round 24a: sparse4 (runs/sparse4/COMMAND.txt: sparse1's recipe from the shipped gds)
# scored at its last epoch (as sparse1 was), and averaged back into gds half and half with the BN statistics
# averaged (gds's own recipe one step on: `gds2-50avg`). Repository root, venv active.
set -euo pipefail
python runs/candidates/weights_only.py runs/sparse4/last.pt /work/cand/parents/sparse4.pt
bash runs/candidates/score.sh sparse4 /work/cand/parents/sparse4.pt
bash runs/candidates/mix.sh gds2-50avg runs/gds-50/best.pt /work/cand/parents/sparse4.pt 0.5 0
