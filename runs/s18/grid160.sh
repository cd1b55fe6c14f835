#!/bin/bash
# (Stopped 2026-12-21 01:45 UTC before its first run ended: the rendered fixtures at 160 px lost row precision on
# the curved segment, runs/s18/val-by-setting.txt; kept as the command that would run the check.)
# Issue 19: the shipped model's closed-loop grid (runs/sim/ship_grid.sh, seed 1, rows.track on: the default)
# with the row stage on a 160 px working grid (runs/s18/work_height_160.toml) instead of 256; compare with
# the track-*-s1 runs (the same grid at 256): python runs/track/sim_compare.py-style, runs/s18/sim-compare.md.
# Usage (venv active, PYTHONPATH at the tree): bash runs/s18/grid160.sh
cd "$(dirname "$0")/../.." || exit 1
mkdir -p /tmp/eor
L="--latency-ms 180 --config runs/s18/work_height_160.toml"
P=wh160; S=1
cat > /tmp/eor/ship-$P-$S.a <<LIST
$P-scen-rough-v1-s$S --distance 100 --radius 0 --speed 1 --seed $S --scenario rough $L
$P-scen-maize-v2-s$S --distance 100 --radius 0 --speed 2 --seed $S --scenario maize $L
$P-headland-r0-s$S --distance 60 --radius 0 --speed 1 --seed $S --headland $L
$P-straight-s$S --distance 100 --radius 0 --speed 1 --seed $S $L
$P-scen-beet-young-v2-s$S --distance 100 --radius 0 --speed 2 --seed $S --scenario beet-young $L
LIST
cat > /tmp/eor/ship-$P-$S.b <<LIST
$P-scen-lettuce-v1-s$S --distance 100 --radius 0 --speed 1 --seed $S --scenario lettuce $L
$P-scen-beet-late-v1-s$S --distance 100 --radius 0 --speed 1 --seed $S --scenario beet-late $L
$P-scen-dense-weeds-v1-s$S --distance 100 --radius 0 --speed 1 --seed $S --scenario dense-weeds $L
$P-scen-hard-sun-v1-s$S --distance 100 --radius 0 --speed 1 --seed $S --scenario hard-sun $L
$P-scen-maize-v1-s$S --distance 100 --radius 0 --speed 1 --seed $S --scenario maize $L
$P-scen-beet-young-v1-s$S --distance 100 --radius 0 --speed 1 --seed $S --scenario beet-young $L
$P-headland-r30-s$S --distance 60 --radius 30 --speed 1 --seed $S --headland $L
$P-curved30-s$S --distance 100 --radius 30 --speed 1 --seed $S $L
LIST
runs/sim/run_eor.sh /tmp/eor/ship-$P-$S.a &
runs/sim/run_eor.sh /tmp/eor/ship-$P-$S.b &
wait
