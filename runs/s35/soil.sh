#!/bin/bash
# The suite's rendered sets on real soil (soil:*, lab.surface) and its held-out crops for candidates already
# scored, each from its INT8 export (NAME=MODEL.onnx): runs/candidates/NAME/suite-soil/. Repository root, venv active:
#   bash runs/s35/soil.sh NAME=MODEL.onnx ...
set -euo pipefail
soil=soil:maize,soil:lettuce,soil:beet-late,soil:wide-canopy,soil:narrow-rows,soil:dense-weeds,soil:other-cameras
for nm in "$@"; do
  n=${nm%%=*} m=${nm#*=}
  edge-suite ../shared/crdld/val --out runs/candidates/$n/suite-soil --conditions $soil,crop:onion,crop:brassica \
    --rendered 20 --render-dir /work/data/suite-render --model "$m" --no-progress > /dev/null
done
