#!/bin/bash
set -eu
cd /work/main
. .venv/bin/activate
date
edge-suite ../shared/crdld/val --out /work/cand/fgf-30n2048/suite-full --rendered 20 --render-dir /work/data/suite-render \
  --model /work/cand/fgf-30n2048/ship-models/croprow_unet_int8.onnx --no-progress
date
edge-suite ../shared/crdld/val --out /work/cand/gd4-s25/suite-full --rendered 20 --render-dir /work/data/suite-render \
  --model edge/models/croprow_unet_int8.onnx --no-progress
date
