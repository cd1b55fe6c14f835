#!/bin/bash
# Issue 15, twenty-sixth session, round 20b: the two lineages half and half. The fold-lineage soup fggf-30n2048
# (runs/s26/fold_lineage2.sh) leads the shipped gd4 on the suite's real images and greyscale and trails it on the
# fixtures (curved left) and the centre angle; 0.5 gd4 (lifted to the fold stem as the fold runs started) + 0.5
# fggf-30n2048, BN re-estimated on 2,048 views of CRDLD + pseudo-labels (gdx-50n2048) and kept averaged (gdx-50avg),
# each scored by runs/candidates/score.sh (repo root, venv active).
set -euo pipefail
edge-soup runs/gd4-30/best.pt /work/cand/fggf-30n2048/run/best.pt --alpha 0.5 --out /work/cand/gdx-50n2048/run \
  --data ../shared/crdld --extra /work/data/pseudo1 --recalib 2048
bash runs/candidates/score.sh gdx-50n2048 /work/cand/gdx-50n2048/run/best.pt
edge-soup runs/gd4-30/best.pt /work/cand/fggf-30n2048/run/best.pt --alpha 0.5 --out /work/cand/gdx-50avg/run \
  --data ../shared/crdld --recalib 0
bash runs/candidates/score.sh gdx-50avg /work/cand/gdx-50avg/run/best.pt
