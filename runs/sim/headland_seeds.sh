#!/bin/bash
# Both headland runs of the ship grid (60 m of rows then a headland, straight and radius 30 m, 1 m/s, command latency
# 180 ms) for more seeds of one model, one run_eor.sh worker per seed; then runs/sim/eor-runs.log has their checks.
#   PYTHONPATH=$PWD runs/sim/headland_seeds.sh PREFIX MODEL.onnx SEED [SEED ...]   (venv active)
cd "$(dirname "$0")/../.." || exit 1
[ $# -ge 3 ] || { echo "headland_seeds.sh: usage: PREFIX MODEL.onnx SEED [SEED ...]" >&2; exit 2; }
p=$1; m=$2; shift 2
mkdir -p /tmp/eor
for s in "$@"; do
  printf '%s\n' "$p-headland-r30-s$s --distance 60 --radius 30 --speed 1 --seed $s --headland --latency-ms 180 --model $m" \
    "$p-headland-r0-s$s --distance 60 --radius 0 --speed 1 --seed $s --headland --latency-ms 180 --model $m" > /tmp/eor/$p-hl-s$s
  runs/sim/run_eor.sh /tmp/eor/$p-hl-s$s &
done
wait
