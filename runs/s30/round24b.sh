#!/bin/bash
# Issue 15, thirtieth session, round 24b: fold3 (runs/fold3/COMMAND.txt: fold1's distillation recipe from the
# shipped gds, taught by it) at its last epoch; averaged back into gds half and half (`gdf3-50avg`); and the
# three-way average 0.5 gds + 0.25 sparse4 + 0.25 fold3 (`gdsf-50avg`: the two fine-tunes averaged first), BN
# statistics averaged throughout. Repository root, venv active; after round24a.sh.
set -euo pipefail
python runs/candidates/weights_only.py runs/fold3/last.pt /work/cand/parents/fold3.pt
bash runs/candidates/score.sh fold3 /work/cand/parents/fold3.pt
bash runs/candidates/mix.sh gdf3-50avg runs/gds-50/best.pt /work/cand/parents/fold3.pt 0.5 0
edge-soup /work/cand/parents/sparse4.pt /work/cand/parents/fold3.pt --alpha 0.5 --out /work/cand/sf3-50avg/run \
  --data ../shared/crdld --extra /work/data/pseudo1 --recalib 0 --note "sf3-50avg: 0.5 sparse4 + 0.5 fold3"
bash runs/candidates/mix.sh gdsf-50avg runs/gds-50/best.pt /work/cand/sf3-50avg/run/best.pt 0.5 0
python3 runs/candidates/compare.py runs/candidates/gds-50avg/suite/suite.json \
  runs/candidates/{sparse4,gds2-50avg,fold3,gdf3-50avg,gdsf-50avg}/suite/suite.json > runs/s30/compare-round24.txt
