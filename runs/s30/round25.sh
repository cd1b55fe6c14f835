#!/bin/bash
# Issue 15, thirtieth session, round 25: amal1 (runs/amal1/COMMAND.txt: fold3 teaches the CRDLD views, sparse4 the
# renders, from gds) at its last epoch, and half and half with gds (BN averaged). Repository root, venv active.
set -euo pipefail
python runs/candidates/weights_only.py runs/amal1/last.pt /work/cand/parents/amal1.pt
bash runs/candidates/score.sh amal1 /work/cand/parents/amal1.pt
bash runs/candidates/mix.sh gda1-50avg runs/gds-50/best.pt /work/cand/parents/amal1.pt 0.5 0
python3 runs/candidates/compare.py runs/candidates/gds-50avg/suite/suite.json \
  runs/candidates/{sparse4,fold3,gdsf-50avg,amal1,gda1-50avg}/suite/suite.json > runs/s30/compare-round25.txt
