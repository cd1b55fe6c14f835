#!/bin/bash
# Issue 18's grid, two runs at a time (two run_eor.sh workers), most needed first: the headland runs
# (60 m, radius 0 and 30, seeds 1-5), then every scenario at 1 m/s plus beet-young and maize at 2 m/s
# (100 m), seed 1, then seeds 2 and 3. All with the shipped model and the 180 ms command latency
# measured on this machine. Usage (venv active, PYTHONPATH at the tree):
#   nohup runs/sim/eor_grid.sh > /tmp/eor/grid.out 2>&1 &
cd "$(dirname "$0")/../.." || exit 1
mkdir -p /tmp/eor
L="--latency-ms 180"
{
  for s in 1 2 3 4 5; do
    for r in 0 30; do echo "headland-r$r-s$s --distance 60 --radius $r --speed 1 --seed $s --headland $L"; done
  done
  for s in 1 2 3; do
    for sc in beet-young beet-late maize lettuce dense-weeds hard-sun rough; do
      echo "scen-$sc-v1-s$s --distance 100 --radius 0 --speed 1 --seed $s --scenario $sc $L"
    done
    for sc in beet-young maize; do
      echo "scen-$sc-v2-s$s --distance 100 --radius 0 --speed 2 --seed $s --scenario $sc $L"
    done
  done
} > /tmp/eor/grid.all
# deal the list out to two workers alternately, so both work down it in order
awk 'NR % 2 == 1' /tmp/eor/grid.all > /tmp/eor/grid.a
awk 'NR % 2 == 0' /tmp/eor/grid.all > /tmp/eor/grid.b
runs/sim/run_eor.sh /tmp/eor/grid.a &
runs/sim/run_eor.sh /tmp/eor/grid.b &
wait
