#!/bin/bash
# Issue 15, twenty-ninth session, round 23f: seeds 2 and 3 of the closed-loop ship grid (13 runs each,
# runs/sim/ship_grid.sh) for gds-50avg's ship export (the copy made by runs/s29/gds_avg_ship_checks.sh), both seeds
# at once, then the summary of seeds 1-3 beside gd4's (runs/sim/ship_summary.py).
#   bash runs/s29/gds_avg_seeds23.sh   (repo root, venv active)
set -euo pipefail
PYTHONPATH=$PWD SIM_EXTRA="--model /work/cand/gdsavg-grid.onnx" runs/sim/ship_grid.sh gdsa 2 &
PYTHONPATH=$PWD SIM_EXTRA="--model /work/cand/gdsavg-grid.onnx" runs/sim/ship_grid.sh gdsa 3 &
wait
python runs/sim/ship_summary.py gdsa gd4s30 > runs/s29/sim-summary-gdsa.md
