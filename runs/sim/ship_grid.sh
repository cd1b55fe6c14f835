#!/bin/bash
# The closed-loop check of a newly shipped model (issue 15): seed SEED (default 1) of issue 18's grid (headland 60 m at
# radius 0 and 30; every scenario at 1 m/s, beet-young and maize at 2 m/s, 100 m) and issue 8's straight and
# curved 100 m runs, command latency 180 ms, two at a time (run_eor.sh workers; the curved headland and curved runs,
# the ones that have told models apart, start first).
# Names get the prefix PREFIX- (default wise, the model shipped 2026-12-15 10:30); each run is checked against its limits by eor_check.py (eor-runs.log).
# Usage (venv active, PYTHONPATH at the tree): [SIM_EXTRA="--config FILE"] runs/sim/ship_grid.sh [PREFIX [SEED]]
cd "$(dirname "$0")/../.." || exit 1
mkdir -p /tmp/eor
L="--latency-ms 180 ${SIM_EXTRA:-}"  # SIM_EXTRA: more edge-sim options for every run (e.g. --config FILE)
P=${1:-wise}
S=${2:-1}
cat > /tmp/eor/ship-$P-$S.a <<LIST
$P-scen-rough-v1-s$S --distance 100 --radius 0 --speed 1 --seed $S --scenario rough $L
$P-scen-maize-v2-s$S --distance 100 --radius 0 --speed 2 --seed $S --scenario maize $L
$P-headland-r0-s$S --distance 60 --radius 0 --speed 1 --seed $S --headland $L
$P-straight-s$S --distance 100 --radius 0 --speed 1 --seed $S $L
LIST
cat > /tmp/eor/ship-$P-$S.b <<LIST
$P-headland-r30-s$S --distance 60 --radius 30 --speed 1 --seed $S --headland $L
$P-curved30-s$S --distance 100 --radius 30 --speed 1 --seed $S $L
$P-scen-lettuce-v1-s$S --distance 100 --radius 0 --speed 1 --seed $S --scenario lettuce $L
$P-scen-beet-late-v1-s$S --distance 100 --radius 0 --speed 1 --seed $S --scenario beet-late $L
$P-scen-dense-weeds-v1-s$S --distance 100 --radius 0 --speed 1 --seed $S --scenario dense-weeds $L
$P-scen-hard-sun-v1-s$S --distance 100 --radius 0 --speed 1 --seed $S --scenario hard-sun $L
$P-scen-maize-v1-s$S --distance 100 --radius 0 --speed 1 --seed $S --scenario maize $L
$P-scen-beet-young-v1-s$S --distance 100 --radius 0 --speed 1 --seed $S --scenario beet-young $L
$P-scen-beet-young-v2-s$S --distance 100 --radius 0 --speed 2 --seed $S --scenario beet-young $L
LIST
runs/sim/run_eor.sh /tmp/eor/ship-$P-$S.a &
runs/sim/run_eor.sh /tmp/eor/ship-$P-$S.b &
wait
