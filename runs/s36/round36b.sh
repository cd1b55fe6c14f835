#!/bin/bash
# Round 36b: train gdgcm1 (runs/gdgcm1/COMMAND.txt), score it and its half soup with gds (BN averaged, as gds was
# made), both on real soil and the held-out crops, and compare with round 36's. Repository root, venv active:
#   bash runs/s36/round36b.sh
set -euo pipefail
bash <(grep -v '^#' runs/gdgcm1/COMMAND.txt)
bash runs/candidates/score.sh gdgcm1 runs/gdgcm1/last.pt
bash runs/candidates/mix.sh gdgcm1-50avg runs/gds-50/best.pt runs/gdgcm1/last.pt 0.5 0
S=/work/cand
bash runs/s35/soil.sh gdgcm1=$S/gdgcm1/models/croprow_unet_int8.onnx gdgcm1-50avg=$S/gdgcm1-50avg/models/croprow_unet_int8.onnx
python3 runs/candidates/compare.py runs/candidates/gds-50avg/suite/suite.json \
  runs/candidates/{gdq2,gdgc1,gdgc1-50avg,gdgcm1,gdgcm1-50avg}/suite/suite.json > runs/s36/compare-round36b.txt
python3 runs/candidates/compare.py runs/s35/suite-full-gds/suite.json \
  runs/candidates/{gdq2,gdgc1,gdgc1-50avg,gdgcm1,gdgcm1-50avg}/suite-soil/suite.json > runs/s36/soil-round36b.txt
echo "round36b done"
