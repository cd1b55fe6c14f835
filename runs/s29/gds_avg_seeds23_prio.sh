#!/bin/bash
# Issue 15, twenty-ninth session: runs/s29/gds_avg_seeds23.sh's second list of each seed restarted with the curved runs
# first (the headland at 30 m radius, where the fold-lineage candidates' row ends came early or late, and the 30 m
# curve), so that the end-of-row results arrive first; run_eor.sh skips runs whose JSON exists.
#   bash runs/s29/gds_avg_seeds23_prio.sh   (repo root, venv active)
set -euo pipefail
for s in 2 3; do
  { grep -E "headland-r30|curved30" /tmp/eor/ship-gdsa-$s.b; grep -vE "headland-r30|curved30" /tmp/eor/ship-gdsa-$s.b; } > /tmp/eor/prio-gdsa-$s
  PYTHONPATH=$PWD runs/sim/run_eor.sh /tmp/eor/prio-gdsa-$s &
done
wait
