#!/bin/bash
# Issue 19, sixteenth session: why the end-to-end ratio to the paper model stays under 110 on this
# machine (a 2-core AMD EPYC VM, Zen 3, AVX2 without VNNI). Run from the repository root, venv active,
# on a quiet machine (the session paused its training with SIGSTOP). Outputs beside this file.
cd "$(dirname "$0")/../.." || exit 1
O=runs/s16
{ uptime; lscpu | grep -E "Model name|Flags" | sed 's/Flags:.*\(avx2\).*/Flags: ... avx2 ... (no avx512, no vnni)/'; } > $O/machine.txt
edge-bench --replay fixtures/ --frames 60 --compare paper --json runs/bench-compare-paper-s16.json --no-progress > runs/bench-compare-paper-s16.txt 2>&1
python $O/precision_ab.py > $O/precision_ab.txt 2>&1
python $O/op_profile.py edge/models/croprow_unet_int8.onnx > $O/op_profile.txt 2>&1
python $O/parallel_tiles_ab.py > $O/parallel_tiles_ab.txt 2>&1
python $O/predict_after_rows.py > $O/predict_after_rows.txt 2>&1
python $O/profile_search.py 1 > $O/profile_search.txt 2>&1
uptime >> $O/machine.txt
