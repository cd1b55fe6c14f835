#!/usr/bin/env bash
# Loss ablation: the same short from-scratch run (seed 0, 3 epochs x 60 steps of 8 images, 256 px,
# first 80 val images) with each loss; compare val IoU (best threshold) per epoch in log.jsonl.
set -euo pipefail
for loss in bce focal bce_dice; do
  edge-train --data ../shared/crdld --out runs/ablation/$loss --loss $loss --epochs 3 --steps-per-epoch 60 \
    --val-limit 80 --seed 0 --threads 1 --no-progress
done
