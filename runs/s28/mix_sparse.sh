#!/bin/bash
# Issue 15, twenty-eighth session, round 22b: the shipped gd4 and sparse1 half and half (round 20b's mix,
# runs/s26/mix.sh, with sparse1 in fggf-30n2048's place): sparse1 leads gd4 on the full suite but fails the curved
# headland; gd4 passes it and draws the least row past a row end (runs/s28/row-end-leak.txt). 0.5 gd4 (lifted to the
# fold stem) + 0.5 sparse1, BN re-estimated on 2,048 views of CRDLD + pseudo-labels, then the first checks
# (runs/s28/first_checks.sh: the round score, the curved headland of seed 1) and the row-end leak.
#   bash runs/s28/mix_sparse.sh   (repo root, venv active; sparse1's weights left the tree: first
#   git show 1585c0c:runs/sparse1/final.pt > runs/sparse1/final.pt)
set -euo pipefail
edge-soup runs/gd4-30/best.pt runs/sparse1/final.pt --alpha 0.5 --out /work/cand/gds-50n2048/run \
  --data ../shared/crdld --extra /work/data/pseudo1 --recalib 2048
bash runs/s28/first_checks.sh gds-50n2048 /work/cand/gds-50n2048/run/best.pt
python runs/candidates/row_end_leak.py --frames 40 gds-50n2048=/work/cand/gds-50n2048/ship-models/croprow_unet_int8.onnx | tail -1
