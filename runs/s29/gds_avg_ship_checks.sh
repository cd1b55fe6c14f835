#!/bin/bash
# Issue 15, twenty-ninth session, round 23e: the ship checks of gds-50avg (runs/s29/gds_avg.sh) that fit one session:
# its ship export (--calib-n 200, as runs/ship-gd4.sh), a copy of it for the closed loop (so the full suite's own
# re-export cannot change the file under the runs), then the full suite (runs/s27/fullsuite.sh: all 237 val images
# per condition, the 7 rendered sets) beside seed 1 of the closed-loop ship grid (13 runs, runs/sim/ship_grid.sh).
#   bash runs/s29/gds_avg_ship_checks.sh   (repo root, venv active, after runs/s29/gds_avg.sh)
set -euo pipefail
d=/work/cand/gds-50avg
edge-export $d/run/best.pt --out $d/ship-models --calib ../shared/crdld/unlabelled/image --calib-n 200 \
  --val ../shared/crdld/val --name gds-50avg > $d/export-report.json
cp $d/ship-models/croprow_unet_int8.onnx /work/cand/gdsavg-grid.onnx
bash runs/s27/fullsuite.sh gds-50avg $d/run/best.pt runs/s29 &
PYTHONPATH=$PWD SIM_EXTRA="--model /work/cand/gdsavg-grid.onnx" runs/sim/ship_grid.sh gdsa 1 &
wait
python runs/sim/ship_summary.py gdsa gd4s30 > runs/s29/sim-summary-gdsa.md
