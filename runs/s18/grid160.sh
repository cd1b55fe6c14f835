#!/bin/bash
# (Stopped 2026-12-21 01:45 UTC before its first run ended: the rendered fixtures at 160 px lost row precision on
# the curved segment, runs/s18/val-by-setting.txt; kept as the command that would run the check.)
# Issue 19: the shipped model's closed-loop grid (runs/sim/ship_grid.sh, seed 1, rows.track on: the default)
# with the row stage on a 160 px working grid (runs/s18/work_height_160.toml) instead of 256; the runs are
# runs/sim/wh160-*-s1.json, to set beside the same grid at 256 (runs/sim/track-*-s1.json).
# Usage (venv active, PYTHONPATH at the tree): bash runs/s18/grid160.sh
cd "$(dirname "$0")/../.." || exit 1
SIM_EXTRA="--config runs/s18/work_height_160.toml" runs/sim/ship_grid.sh wh160 1
