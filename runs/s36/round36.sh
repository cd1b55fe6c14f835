#!/bin/bash
# Round 36: score gdgc1 (runs/gdgc1/COMMAND.txt, CRDLD views grey, renders in colour) when its 4 epochs are done,
# then its half soup with gds (BN averaged, as gds was made) and both on real soil / held-out crops.
# Repository root, venv active: bash runs/s36/round36.sh
set -euo pipefail
until [ "$(wc -l < runs/gdgc1/log.jsonl 2>/dev/null || echo 0)" -ge 4 ]; do sleep 20; done
sleep 10  # last.pt is written after the log line
bash runs/candidates/score.sh gdgc1 runs/gdgc1/last.pt
bash runs/candidates/mix.sh gdgc1-50avg runs/gds-50/best.pt runs/gdgc1/last.pt 0.5 0
S=/work/cand
bash runs/s35/soil.sh gdgc1=$S/gdgc1/models/croprow_unet_int8.onnx gdgc1-50avg=$S/gdgc1-50avg/models/croprow_unet_int8.onnx
python3 runs/candidates/compare.py runs/candidates/gds-50avg/suite/suite.json runs/candidates/gdq2/suite/suite.json \
  runs/candidates/{gdgc1,gdgc1-50avg,gdmo-30avg}/suite/suite.json > runs/s36/compare-round36.txt
python3 runs/candidates/compare.py runs/s35/suite-full-gds/suite.json \
  runs/candidates/{gdq2,gdgc1,gdgc1-50avg,gdmo-30avg}/suite-soil/suite.json > runs/s36/soil-round36.txt
echo "round36 done"
