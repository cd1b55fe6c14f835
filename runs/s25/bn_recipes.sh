#!/bin/bash
# Issue 15, twenty-fifth session: the shipped gd4's own weights (0.7 g12 + 0.3 dist4) with its BN statistics
# estimated other ways. gd4 re-estimated them on 512 views of CRDLD train + pseudo-labels with edge-soup's default,
# mild augmentation (grey 0.3, no hard sun, no camera changes, no mount warps); gd4-avg (runs/s25 round 18) keeps the
# parents' averaged statistics instead. These draw the views as the parents were trained:
#   rA: 35 % of the views from the renders + pseudo-labels (gen1's share), edge-soup's default augmentation
#   rB: the same views with the parents' light, camera and mount changes (mount 0.35, hard sun 0.3, camera 0.4, grey 0.4)
# and, to size the noise of the re-estimation itself, gd4's own recipe (runs/ship-gd4.sh step 1) with other draws:
#   s1, s2: the same 512-view recipe, --seed 1 and 2 (gd4: seed 0)
#   n2048s0, n2048s1: the same recipe on 2,048 views, draws 0 and 1 (does a larger sample take the noise out?)
#   bash runs/s25/bn_recipes.sh rA|rB|s1|s2|n2048s0|n2048s1   (repo root, venv active; writes /work/cand/gd4-NAME, runs/candidates/gd4-NAME)
set -euo pipefail
v=$1
mix="--extra /work/data/render-dr1 --extra /work/data/pseudo1 --extra-share 0.35"
case $v in
  rA) opts="$mix" ;;
  rB) opts="$mix --mount 0.35 --hard-sun 0.3 --camera 0.4 --grey 0.4" ;;
  s1|s2) opts="--extra /work/data/pseudo1 --seed ${v#s}" ;;
  n2048s0|n2048s1) opts="--extra /work/data/pseudo1 --seed ${v#n2048s}" ;;
  *) echo "bn_recipes.sh: unknown variant '$v' (rA, rB, s1, s2, n2048s0, n2048s1)" >&2; exit 2 ;;
esac
views=512; [[ $v == n2048* ]] && views=2048
edge-soup runs/g12/best.pt runs/dist4/final.pt --alpha 0.3 --out /work/cand/gd4-$v/run --data ../shared/crdld \
  --recalib $views $opts
bash runs/candidates/score.sh gd4-$v /work/cand/gd4-$v/run/best.pt
