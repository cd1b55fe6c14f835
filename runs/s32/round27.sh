#!/bin/bash
# Round 27 (issue 15, 2026-12-25, thirty-second session): the levers one at a time. Every earlier candidate changed
# several things at once (renders + pseudo-labels + field augmentation, or a teacher with them), so the ablation
# table could not say what each was worth alone. Here each run is the same short fine-tune of the pre-issue-15
# model (runs/ctx4/best.pt, CRDLD only, edge-ctx4, 30 % greyscale views) with ONE lever added, same seed, lr and
# epochs; abl-base adds none and is the control of the other three:
#   abl-base    CRDLD only, the augmentation ctx4 was trained with
#   abl-render  + domain-randomised renders and `sparse` renders (exact labels), 20 % of each epoch's views
#   abl-pseudo  + the 226 fan-checked pseudo-labels of CRDLD's unlabelled frames, 20 % of each epoch's views
#   abl-aug     + the field augmentation: other mounts 0.4, hard sun 0.2, other cameras 0.3 (gen2's shares)
# and two more (round 27b, runs/s32/round27b.sh runs them after these four):
#   abl-distill + consistency distillation from the start itself (runs/ctx4/best.pt, W 0.7): the teacher sees
#               each view before the light and camera changes, the student after them
#   abl-all     every lever above together (renders + pseudo-labels at 20 % of the views, field augmentation),
#               no teacher: are the levers additive?
# Each is then scored as every candidate is (runs/candidates/score.sh: INT8 export, val, 20-image suite, fixtures,
# greyscale val, row-end leak). Run from the repository root with the venv active:
#   setsid nohup bash runs/s32/round27.sh > runs/s32/round27.out 2>&1 < /dev/null &
# ONLY="NAME ..." runs just those.
set -uo pipefail
common=(--data ../shared/crdld --spec edge-ctx4 --init runs/ctx4/best.pt --epochs 3 --batch 8 --lr 3e-4
        --loss bce_dice --pos-weight 3.0 --grey 0.3 --seed 80 --threads 2 --no-progress)
train() {  # NAME NOTE ARGS...
  local name=$1 note=$2; shift 2
  mkdir -p runs/$name
  echo "$(date -u +%FT%TZ) train $name" >&2
  nice -n 5 edge-train "${common[@]}" "$@" --out runs/$name --note "round 27 ablation: $note" >> runs/$name/train.out 2>&1
}
score() {
  echo "$(date -u +%FT%TZ) score $1" >&2
  nice -n 5 bash runs/candidates/score.sh "$1" runs/$1/last.pt > runs/s32/score-$1.out 2>&1
}
for name in ${ONLY:-abl-base abl-render abl-pseudo abl-aug}; do
  case $name in
    abl-base) train $name "CRDLD only (the control)" ;;
    abl-render) train $name "+ renders (dr + sparse), 20 % of views" \
                  --extra /work/data/render-dr1 --extra /work/data/render-sparse1 --extra-share 0.2 ;;
    abl-pseudo) train $name "+ fan-checked pseudo-labels, 20 % of views" --extra /work/data/pseudo1 --extra-share 0.2 ;;
    abl-aug) train $name "+ field augmentation (mount 0.4, hard sun 0.2, camera 0.3)" \
               --mount 0.4 --hard-sun 0.2 --camera 0.3 ;;
    abl-distill) train $name "+ consistency distillation from the start (W 0.7)" \
                   --teacher runs/ctx4/best.pt --distill 0.7 ;;
    abl-all) train $name "+ renders and pseudo-labels (20 % of views) + field augmentation" \
               --extra /work/data/render-dr1 --extra /work/data/render-sparse1 --extra /work/data/pseudo1 \
               --extra-share 0.2 --mount 0.4 --hard-sun 0.2 --camera 0.3 ;;
    *) echo "round27.sh: unknown run $name" >&2; false ;;
  esac && score $name
done
echo "$(date -u +%FT%TZ) round 27 (${ONLY:-all four}) done" >&2
