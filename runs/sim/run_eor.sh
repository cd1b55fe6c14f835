#!/bin/bash
# The end-of-row and scenario runs of issue 18, one after another (nice 10): runs/sim/run_eor.sh LIST
# LIST lines: name args...; each writes runs/sim/<name>.json (a run whose JSON exists is skipped), a
# log line to runs/sim/eor-runs.log with the check against the limits (runs/sim/eor_check.py; a
# failing run also gets runs/sim/<name>.png). Needs the venv active and PYTHONPATH at the tree.
cd "$(dirname "$0")/../.." || exit 1
mkdir -p /tmp/eor
while read -r name args; do
  [ -z "$name" ] && continue
  [ -f "runs/sim/$name.json" ] && continue
  t0=$(date +%s)
  rev=$(git rev-parse --short HEAD)$(git diff --quiet HEAD -- edge lab || echo +dirty)
  nice -n 10 python -m lab.sim $args --json "runs/sim/$name.json" --quiet > "/tmp/eor/$name.out" 2>&1  # = edge-sim
  rc=$?
  check=$( [ -f "runs/sim/$name.json" ] && nice -n 10 python runs/sim/eor_check.py "runs/sim/$name.json" 2>&1 | tail -1)
  echo "$name rc=$rc wall_s=$(( $(date +%s) - t0 )) commit=$rev edge-sim $args --json runs/sim/$name.json :: $check :: $(grep -v Warning "/tmp/eor/$name.out" | tail -2 | tr '\n' ' ')" >> runs/sim/eor-runs.log
done < "$1"
