#!/bin/bash
# Issue 15, twenty-ninth session, round 23c: the shipped gd4 and sparse3's best epoch (epoch 3: sparse1's recipe
# without the fold stem, gd4's own architecture) half and half, BN on 2,048 views of CRDLD + pseudo-labels (as
# gds-50n2048, runs/s28/mix_sparse.sh), then the round score (runs/candidates/score.sh).
#   bash runs/s29/mix_sparse3.sh   (repo root, venv active; runs/sparse3/best.pt from runs/sparse3/COMMAND.txt)
set -euo pipefail
edge-soup runs/gd4-30/best.pt runs/sparse3/best.pt --alpha 0.5 --out /work/cand/gd3-50n2048/run \
  --data ../shared/crdld --extra /work/data/pseudo1 --recalib 2048
bash runs/candidates/score.sh gd3-50n2048 /work/cand/gd3-50n2048/run/best.pt
