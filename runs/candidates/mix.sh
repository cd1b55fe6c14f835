#!/bin/bash
# One issue-15 weight-average candidate, made and scored as every soup round does (the earlier rounds' soups were
# written out one script each: runs/s26/mix.sh, runs/s28/mix_sparse.sh, runs/s29/mix_sparse70.sh, mix_sparse3.sh,
# gds_avg.sh; this is the same two steps with the choices as arguments):
#   bash runs/candidates/mix.sh NAME A.pt B.pt ALPHA RECALIB
# makes (1 - ALPHA) A + ALPHA B with `edge-soup` into /work/cand/NAME/run (A lifted to B's fold stem or context
# layers where B has them), its batch-norm statistics averaged from the parents (RECALIB 0, no random draw) or
# re-estimated on RECALIB training views of CRDLD + the pseudo-labels in /work/data/pseudo1, then scores it with
# runs/candidates/score.sh NAME (INT8 export, val, the 20-image suite, fixtures, greyscale val, row-end leak).
# Repository root, venv active.
set -euo pipefail
usage="usage: mix.sh NAME A.pt B.pt ALPHA RECALIB   (ALPHA: B's share in (0, 1); RECALIB: 0 = averaged, N = N views)"
[ $# -eq 5 ] || { echo "mix.sh: $usage" >&2; exit 2; }
name=$1 a=$2 b=$3 alpha=$4 recalib=$5
for f in "$a" "$b"; do [ -f "$f" ] || { echo "mix.sh: no checkpoint $f ($usage)" >&2; exit 2; }; done
[[ $recalib =~ ^[0-9]+$ ]] || { echo "mix.sh: RECALIB must be a whole number of views, not '$recalib' ($usage)" >&2; exit 2; }
edge-soup "$a" "$b" --alpha "$alpha" --out "/work/cand/$name/run" --data ../shared/crdld --extra /work/data/pseudo1 \
  --recalib "$recalib" --note "$name: (1 - $alpha) $a + $alpha $b, recalib $recalib"
bash runs/candidates/score.sh "$name" "/work/cand/$name/run/best.pt"
