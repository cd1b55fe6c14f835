#!/bin/bash
# The scoring steps of a one-run fine-tune round from the shipped gds (rounds 28 and 30):
#   bash runs/candidates/finetune_round.sh RUN DIR ROUND BASE NAME...
# waits for the training run runs/RUN to end, scores its last.pt (runs/candidates/score.sh RUN, log DIR/score-RUN.out),
# keeps its weights as /work/cand/parents/RUN.pt, averages them half and half with gds, BN statistics averaged, and
# scores that (RUN-50avg, runs/candidates/mix.sh), then writes DIR/compare-roundROUND.txt (runs/candidates/compare.py,
# BASE's suite first, then each NAME's) and DIR/lever-table-roundROUND.md (runs/s32/lever_table.py BASE NAME...).
# Repository root, venv active.
set -euo pipefail
[ $# -ge 5 ] || { echo "usage: finetune_round.sh RUN DIR ROUND BASE NAME..." >&2; exit 2; }
run=$1 dir=$2 round=$3 base=$4; shift 4
while pgrep -f "out runs/$run" > /dev/null; do sleep 20; done
bash runs/candidates/score.sh "$run" "runs/$run/last.pt" > "$dir/score-$run.out" 2>&1
python runs/candidates/weights_only.py "runs/$run/last.pt" "/work/cand/parents/$run.pt"
bash runs/candidates/mix.sh "$run-50avg" runs/gds-50/best.pt "/work/cand/parents/$run.pt" 0.5 0 > "$dir/score-$run-50avg.out" 2>&1
suites=(); for n in "$base" "$@"; do suites+=("runs/candidates/$n/suite/suite.json"); done
python3 runs/candidates/compare.py "${suites[@]}" > "$dir/compare-round$round.txt"
python3 runs/s32/lever_table.py "$base" "$@" > "$dir/lever-table-round$round.md"
echo "$(date -u +%FT%TZ) round $round done" >&2
