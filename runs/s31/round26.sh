#!/bin/bash
# Issue 15, thirty-first session, round 26: noisy-student self-training (edge-train --unlabelled). Waits for noisy1
# (runs/noisy1/COMMAND.txt), starts noisy2 (runs/noisy2/COMMAND.txt), scores noisy1 at its last epoch and half and
# half with gds (BN averaged) beside it, then noisy2 and its half soup when it ends. Repository root, venv active.
set -euo pipefail
while [ "$(wc -l < runs/noisy1/log.jsonl 2>/dev/null || echo 0)" -lt 4 ]; do sleep 30; done
sleep 10
bash -c "$(grep -v '^#' runs/noisy2/COMMAND.txt)"
python runs/candidates/weights_only.py runs/noisy1/last.pt /work/cand/parents/noisy1.pt
bash runs/candidates/score.sh noisy1 /work/cand/parents/noisy1.pt
bash runs/candidates/mix.sh gdn1-50avg runs/gds-50/best.pt /work/cand/parents/noisy1.pt 0.5 0
while [ "$(wc -l < runs/noisy2/log.jsonl 2>/dev/null || echo 0)" -lt 4 ]; do sleep 30; done
sleep 10
python runs/candidates/weights_only.py runs/noisy2/last.pt /work/cand/parents/noisy2.pt
bash runs/candidates/score.sh noisy2 /work/cand/parents/noisy2.pt
bash runs/candidates/mix.sh gdn2-50avg runs/gds-50/best.pt /work/cand/parents/noisy2.pt 0.5 0
python3 runs/candidates/compare.py runs/candidates/gds-50avg/suite/suite.json \
  runs/candidates/{fold3,gdf3-50avg,noisy1,gdn1-50avg,noisy2,gdn2-50avg}/suite/suite.json > runs/s31/compare-round26.txt
