#!/usr/bin/env bash
# Issue 8's runs: 100 m at 1 m/s, straight and radius-30 m rows, seeds 1-5, gaps and weeds on (the
# edge-sim defaults: 0.5 weeds/m2, a long gap 6 % per 3 m), with the shipped model; two at a time (venv active).
set -euo pipefail
cd "$(dirname "$0")/../.."
run() {
  local radius=$1 seed=$2 name
  if [ "$radius" = 0 ]; then name=straight-seed$seed; else name=curved$radius-seed$seed; fi
  edge-sim --distance 100 --radius "$radius" --speed 1 --seed "$seed" --quiet \
    --json runs/sim/$name.json --plot runs/sim/$name.png > runs/sim/$name.out 2>&1
  head -1 runs/sim/$name.out
}
export -f run
printf '%s\n' "0 1" "30 1" "0 2" "30 2" "0 3" "30 3" "0 4" "30 4" "0 5" "30 5" | xargs -P 2 -L 1 bash -c 'run $0 $1'
