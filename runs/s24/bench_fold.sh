#!/bin/bash
# The fold-stem net in the whole pipeline beside the shipped model, alternated (issue 15 item 4; this session's CPU,
# nothing else running): edge-bench on the replay fixtures, 40 frames, no capture overlap, three pairs.
#   bash runs/s24/bench_fold.sh FOLD_INT8.onnx > runs/s24/bench-fold.txt
set -euo pipefail
fold=$1; tmp=$(mktemp -d)
echo "# pair model decode tile infer stitch rows end_to_end (p50 ms)"
for pair in 1 2 3; do
  for m in edge/models/croprow_unet_int8.onnx "$fold"; do
    edge-bench --replay fixtures/ --frames 40 --overlap-frames 0 --model "$m" --json $tmp/b.json --no-progress > /dev/null || [ $? -eq 3 ]
    python3 - "$pair" "$m" $tmp/b.json <<'PY'
import json, sys
d = json.load(open(sys.argv[3])); s = d["stages"]
print(sys.argv[1], "shipped" if "edge/models" in sys.argv[2] else "fold", *(f"{s[k]['p50_ms']:.2f}" for k in ("decode", "tile", "infer", "stitch", "rows")), f"{d['end_to_end']['p50_ms']:.2f}")
PY
  done
done
