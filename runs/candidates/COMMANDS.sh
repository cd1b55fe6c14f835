#!/bin/bash
# Issue 15 candidates (not shipped): how each was made and scored. Run from the repository root with the
# venv active; the extra training data as in runs/gen1/COMMAND.txt. Measured 2026-12-15 06:28-07:17 UTC
# on the shared 2-core machine (load 5-12), commit a9ba0e0 + the runtime of 7d3105a.
set -e
# runs/gen1/final.pt holds the weights of the runs/gen1/last.pt (epoch 12) the averages were made from.
# the weight averages (edge-soup: WiSE-FT, BN re-estimated on 512 augmented CRDLD train + pseudo-label views)
edge-soup runs/ctx4/best.pt runs/gen1/final.pt --alpha 0.5 --out /work/cand/soup50/run --data ../shared/crdld --extra /work/data/pseudo1 --recalib 512
edge-soup runs/ctx4/best.pt runs/gen1/final.pt --alpha 0.7 --out /work/cand/soup70/run --data ../shared/crdld --extra /work/data/pseudo1 --recalib 512
# each candidate: export (INT8), val, suite   (CK = runs/gen1/final.pt or /work/cand/soupNN/run/best.pt)
for pair in "gen1 runs/gen1/final.pt" "soup50 /work/cand/soup50/run/best.pt" "soup70 /work/cand/soup70/run/best.pt"; do
  set -- $pair; d=/work/cand/$1
  edge-export $2 --out $d/models --calib ../shared/crdld/unlabelled/image --val ../shared/crdld/val --val-limit 20 --name $1
  edge-eval ../shared/crdld/val --model $d/models/croprow_unet_int8.onnx --mode tiles --out $d/eval-val --no-progress
  edge-suite ../shared/crdld/val --out $d/suite --limit 20 --rendered 20 --render-dir /work/data/suite-render \
    --model $d/models/croprow_unet_int8.onnx --no-progress
done
python3 runs/candidates/compare.py runs/suite-shipped/suite.json runs/candidates/{gen1,soup50,soup70}/suite/suite.json
python runs/candidates/infer_ab.py edge/models/croprow_unet_int8.onnx /work/cand/{gen1,soup50,soup70}/models/croprow_unet_int8.onnx
# Round 2 (2026-12-15 09:56-10:35 UTC, quiet machine then load ~4): gen2 (runs/gen2/COMMAND.txt) and averages with it.
# runs/gen2/final.pt = the weights of /work/cand/gen2-final.pt used here (runs/gen2/last.pt after epoch 8).
edge-soup runs/ctx4/best.pt runs/gen2/final.pt --alpha 0.5 --out /work/cand/soup2-50/run --data ../shared/crdld --extra /work/data/pseudo1 --recalib 512
edge-soup runs/gen1/final.pt runs/gen2/final.pt --alpha 0.5 --out /work/cand/g12/run --data ../shared/crdld --extra /work/data/render-dr1 --extra /work/data/pseudo1 --recalib 512
for al in 50 70; do
  edge-soup runs/ctx4/best.pt /work/cand/g12/run/best.pt --alpha 0.$al --out /work/cand/soup3-$al/run --data ../shared/crdld --extra /work/data/pseudo1 --recalib 512
done
# each of gen2 (runs/gen2/final.pt), soup2-50, soup3-50, soup3-70: export, val, suite as in the loop above
# soup3-50 is the shipped croprow-unet-edge16ctx4-wise (runs/ship-wise.sh remakes it bit for bit into runs/g12, runs/wise);
# the full-val suite of it and of ctx4: runs/ship-wise.sh step 4 (runs/suite-full, runs/suite-full-ctx4)
python3 runs/candidates/compare.py runs/suite-shipped/suite.json runs/candidates/{gen1,soup50,soup70,gen2,soup2-50,soup3-50,soup3-70}/suite/suite.json
# Round 3 (2026-12-15 13:31-14:05 UTC, quiet machine then load ~3): gen4 (runs/gen4/COMMAND.txt, a fine-tune of wise)
# alone and averaged back into wise. runs/gen4/final.pt = the weights of the runs/gen4/last.pt used here (epoch 8).
for al in 30 50; do
  edge-soup runs/wise/best.pt runs/gen4/final.pt --alpha 0.$al --out /work/cand/wg4-$al/run --data ../shared/crdld --extra /work/data/pseudo1 --recalib 512
done
# each of gen4 (runs/gen4/final.pt), wg4-30, wg4-50: export, val (--no-baseline), suite as in the loop above
python3 runs/candidates/compare.py runs/candidates/soup3-50/suite/suite.json runs/candidates/{gen4,wg4-30,wg4-50}/suite/suite.json > runs/candidates/compare-gen4.txt
# the finalist wg4-30 exported as runs/ship-wise.sh step 3 would (--calib-n 200, full val) into edge/models, then
# edge-eval ../shared/crdld/val (CRDA 0.743, P 0.949, R 0.972, centre hit 0.996, angle 1.02 deg) and the full suite:
edge-suite ../shared/crdld/val --out runs/candidates/wg4-30/suite-full --rendered 20 --render-dir /work/data/suite-render
python3 runs/candidates/compare.py runs/suite-full-ctx4/suite.json runs/suite-full/suite.json runs/candidates/wg4-30/suite-full/suite.json > runs/candidates/compare-full-wg4.txt
# not shipped (docs/experiments.md); edge/models was restored to wise (sha256 281f567e314f).
# Round 4 (2026-12-15 16:00-16:46 UTC, quiet machine but for the training runs): dist1 (runs/dist1/COMMAND.txt: consistency distillation from
# wise), its best-val-IoU epoch (2), its last epoch (6; runs/dist1/final.pt = those weights) and averaged back into wise.
edge-soup runs/wise/best.pt runs/dist1/final.pt --alpha 0.5 --out /work/cand/wd-50/run --data ../shared/crdld --extra /work/data/pseudo1 --recalib 512
for pair in "dist1-e2 runs/dist1/best.pt" "dist1 runs/dist1/final.pt" "wd-50 /work/cand/wd-50/run/best.pt"; do
  set -- $pair; d=/work/cand/$1
  edge-export $2 --out $d/models --calib ../shared/crdld/unlabelled/image --val ../shared/crdld/val --val-limit 20 --name $1
  edge-eval ../shared/crdld/val --model $d/models/croprow_unet_int8.onnx --mode tiles --no-baseline --out runs/candidates/$1/eval-val --no-progress
  edge-suite ../shared/crdld/val --out runs/candidates/$1/suite --limit 20 --rendered 20 --render-dir /work/data/suite-render \
    --model $d/models/croprow_unet_int8.onnx --no-progress
done
# dist2 (runs/dist2/COMMAND.txt: distillation on CRDLD + pseudo-labels only, no renders, no mount; final.pt = epoch 4),
# exported, val and suite as in the loop above, plus greyscale val:
edge-eval ../shared/crdld/val --model /work/cand/dist2/models/croprow_unet_int8.onnx --transform grey --mode tiles --no-baseline \
  --out runs/candidates/dist2/eval-val-grey --no-progress
# dist2 on the full suite (237 images per condition), beside wise and wg4-30:
edge-suite ../shared/crdld/val --out runs/candidates/dist2/suite-full --rendered 20 --render-dir /work/data/suite-render \
  --model /work/cand/dist2/models/croprow_unet_int8.onnx --no-progress
python3 runs/candidates/compare.py runs/suite-full/suite.json runs/candidates/{wg4-30,dist2}/suite-full/suite.json > runs/candidates/compare-full-dist2.txt
# d12: 0.5 dist1 + 0.5 dist2, BN re-estimated on their data; exported and val as in the loop (val only: worse there)
edge-soup runs/dist1/final.pt runs/dist2/final.pt --alpha 0.5 --out /work/cand/d12/run --data ../shared/crdld \
  --extra /work/data/render-dr1 --extra /work/data/pseudo1 --recalib 512
# dist3 (runs/dist3/COMMAND.txt: dist2's recipe with the renders back; final.pt = epoch 4): export, val, suite as in the loop
python3 runs/candidates/compare.py runs/candidates/soup3-50/suite/suite.json runs/candidates/{dist1-e2,dist1,wd-50,dist2,dist3}/suite/suite.json > runs/candidates/compare-dist1.txt
# none shipped (docs/experiments.md); edge/models is untouched (wise, sha256 281f567e314f).
# Round 5 (2026-12-19/20 UTC, a new 2-core AMD EPYC machine, load 2-4 from the training and a render job): dist2b
# (runs/dist2b/COMMAND.txt: dist2's recipe rerun, dist2's weights were not kept) and its weight averages with wise.
edge-soup runs/wise/best.pt runs/dist2b/last.pt --alpha 0.5 --out /work/cand/wd2-50/run --data ../shared/crdld --extra /work/data/pseudo1 --recalib 512
edge-soup runs/wise/best.pt runs/dist2b/last.pt --alpha 0.3 --out /work/cand/wd2-30/run --data ../shared/crdld --extra /work/data/pseudo1 --recalib 512
for pair in "wd2-50 /work/cand/wd2-50/run/best.pt" "wd2-30 /work/cand/wd2-30/run/best.pt" "dist2b runs/dist2b/last.pt"; do
  set -- $pair; bash runs/candidates/score.sh $1 $2      # export, val, the 20-image suite (the loop above)
done
python3 runs/candidates/compare.py runs/candidates/soup3-50/suite/suite.json runs/candidates/{wd2-50,wd2-30,dist2b}/suite/suite.json \
  runs/candidates/dist2/suite/suite.json > runs/candidates/compare-dist2b.txt
# none shipped (docs/experiments.md); edge/models is untouched (wise, sha256 281f567e314f).
# Round 6 (2026-12-20 UTC, the same AMD EPYC machine): dist2aa (runs/dist2aa/COMMAND.txt: dist2b's recipe and seed with
# area-averaged training views, --area-views).
bash runs/candidates/score.sh dist2aa runs/dist2aa/last.pt
python3 runs/candidates/compare.py runs/candidates/soup3-50/suite/suite.json runs/candidates/{dist2b,dist2aa}/suite/suite.json \
  > runs/candidates/compare-dist2aa.txt
# not shipped (docs/experiments.md); edge/models is untouched (wise, sha256 281f567e314f).
# Round 7 (2026-12-20 UTC, the same AMD EPYC machine): a strip-pooling layer at the bottleneck (spec edge-ctx4s,
# export.model._Strips), added to wise as the identity: strip1 = dist2b's recipe (runs/strip1/COMMAND.txt),
# strip2 = gen4's recipe (runs/strip2/COMMAND.txt); each recipe's old run is the control.
bash runs/candidates/score.sh strip1 runs/strip1/last.pt
python3 runs/candidates/compare.py runs/candidates/soup3-50/suite/suite.json runs/candidates/{dist2b,strip1}/suite/suite.json \
  > runs/candidates/compare-strip1.txt
bash runs/candidates/score.sh strip2 runs/strip2/last.pt
edge-soup runs/wise/best.pt runs/strip2/last.pt --alpha 0.3 --out /work/cand/ws2-30/run --data ../shared/crdld --extra /work/data/pseudo1 --recalib 512
bash runs/candidates/score.sh ws2-30 /work/cand/ws2-30/run/best.pt
python3 runs/candidates/compare.py runs/candidates/soup3-50/suite/suite.json runs/candidates/{gen4,wg4-30,strip2,ws2-30}/suite/suite.json \
  > runs/candidates/compare-strip2.txt
# the closest pair on all 237 val images, six conditions (suite-full6), wise then strip2:
C=greyscale,nir-like,pitch-40,pitch-50,sun-hard,clean
edge-suite ../shared/crdld/val --out runs/candidates/soup3-50/suite-full6 --conditions $C --rendered 0 --no-progress
edge-suite ../shared/crdld/val --out runs/candidates/strip2/suite-full6 --conditions $C --rendered 0 \
  --model /work/cand/strip2/models/croprow_unet_int8.onnx --no-progress
python3 runs/candidates/compare.py runs/candidates/{soup3-50,strip2}/suite-full6/suite.json > runs/candidates/compare-strip2-full6.txt
python runs/candidates/infer_ab.py edge/models/croprow_unet_int8.onnx /work/cand/{strip2,strip1,ws2-30}/models/croprow_unet_int8.onnx
# not shipped (docs/experiments.md); edge/models is untouched (wise, sha256 281f567e314f).

# Round 8 (2026-12-21 UTC, eighteenth session, the 2-core AMD EPYC VM without VNNI: here the shipped INT8 wise scores
# val CRDA 0.745, runs/s18/val-by-setting.txt). aspect1 (renders + pseudo-labels at the tiles' aspect), dist2t (dist2b
# with every view at the tiles' aspect) and its weight average with wise; dist3t (dist3 with the CRDLD views at it).
bash runs/candidates/score.sh aspect1 runs/aspect1/last.pt
python3 runs/candidates/compare.py runs/candidates/soup3-50/suite/suite.json runs/candidates/{gen4,strip2,aspect1}/suite/suite.json \
  > runs/candidates/compare-aspect1.txt
bash runs/candidates/score.sh dist2t runs/dist2t/last.pt
edge-soup runs/wise/best.pt runs/dist2t/last.pt --alpha 0.5 --out /work/cand/wt-50/run --data ../shared/crdld --extra /work/data/pseudo1 --recalib 512
bash runs/candidates/score.sh wt-50 /work/cand/wt-50/run/best.pt
python3 runs/candidates/compare.py runs/candidates/soup3-50/suite/suite.json runs/candidates/{dist2b,dist2t,wt-50}/suite/suite.json \
  > runs/candidates/compare-dist2t.txt
bash runs/candidates/score.sh dist3t runs/dist3t/last.pt
python3 runs/candidates/compare.py runs/s16/suite-shipped/suite.json runs/candidates/{dist3,dist2t,dist3t}/suite/suite.json \
  > runs/candidates/compare-dist3t.txt
# not shipped (docs/experiments.md); edge/models is untouched (wise, sha256 281f567e314f).
# round 9 (2026-12-21, nineteenth session, this CPU): wise's recipe with the real-image run dist2t in place of ctx4
for a in 0.5 0.4 0.3; do n=gd-${a#0.}0
  edge-soup runs/g12/best.pt runs/dist2t/last.pt --alpha $a --out /work/cand/$n/run --data ../shared/crdld --extra /work/data/pseudo1 --recalib 512
  bash runs/candidates/score.sh $n /work/cand/$n/run/best.pt
done
python3 runs/candidates/compare.py runs/s16/suite-shipped/suite.json runs/candidates/{dist2t,gd-50,gd-40,gd-30}/suite/suite.json \
  > runs/candidates/compare-gd.txt
# the two leaders and wise on the first 100 val images per condition and 40 frames per rendered set (one CPU):
edge-suite ../shared/crdld/val --out runs/s19/s100-wise --limit 100 --rendered 40 --render-dir /work/data/suite-render40 \
  --model edge/models/croprow_unet_int8.onnx --no-progress
for n in gd-30 gd-40; do
  edge-suite ../shared/crdld/val --out runs/s19/s100-${n/-/} --limit 100 --rendered 40 --render-dir /work/data/suite-render40 \
    --model /work/cand/$n/models/croprow_unet_int8.onnx --no-progress
done
python3 runs/candidates/compare.py runs/s19/s100-{wise,gd30,gd40}/suite.json > runs/s19/s100-compare.txt
# gd-30, the leader, through the ship checks: exported as a shipped model is (edge-export ... --calib-n 200 --val
# ../shared/crdld/val: byte-identical to /work/cand/gd-30/models, sha256 68c71604581d) into edge/models, then
# runs/eval_model.sh (outputs kept in runs/candidates/gd-30/eval-model/) and runs/sim/ship_grid.sh gd30 1 (stopped
# after its first run, gd30-scen-lettuce-v1-s1). Not shipped (docs/experiments.md): edge/models is back to wise.
# round 10 (2026-12-21, nineteenth session, this CPU): the same soup with dist4 (dist2t's recipe + mount warps) as the anchor
bash runs/candidates/score.sh dist4 runs/dist4/last.pt
edge-soup runs/g12/best.pt runs/dist4/last.pt --alpha 0.3 --out /work/cand/gd4-30/run --data ../shared/crdld --extra /work/data/pseudo1 --recalib 512
bash runs/candidates/score.sh gd4-30 /work/cand/gd4-30/run/best.pt
python3 runs/candidates/compare.py runs/s16/suite-shipped/suite.json runs/candidates/{dist2t,gd-30,dist4,gd4-30}/suite/suite.json \
  > runs/candidates/compare-dist4.txt
edge-eval fixtures --model /work/cand/gd4-30/models/croprow_unet_int8.onnx --mode tiles --no-baseline --out /work/cand/gd4-30/eval-fixtures \
  --no-progress > runs/candidates/gd4-30/eval-fixtures.txt
edge-eval ../shared/crdld/val --transform grey --model /work/cand/gd4-30/models/croprow_unet_int8.onnx --mode tiles --no-baseline \
  --out /work/cand/gd4-30/eval-val-grey --no-progress > runs/candidates/gd4-30/eval-val-grey.txt
edge-suite ../shared/crdld/val --out runs/s19/s100-gd4-30 --limit 100 --rendered 40 --render-dir /work/data/suite-render40 \
  --model /work/cand/gd4-30/models/croprow_unet_int8.onnx --no-progress
python3 runs/candidates/compare.py runs/s19/s100-{wise,gd30,gd40,gd4-30}/suite.json > runs/s19/s100-compare.txt
# not shipped yet (docs/experiments.md): the closed-loop grid is still to run; edge/models is wise.
# (twentieth session, 2026-12-21) the closed-loop grid finished, then seeds 2 and 3 of the curved runs:
SIM_EXTRA="--model /work/cand/gd4-30/models/croprow_unet_int8.onnx" PYTHONPATH=$PWD runs/sim/ship_grid.sh gd4s30 1
# (gd4s30-headland-r30-s2/-s3 and gd4s30-curved30-s2/-s3: the same lines as ship_grid.sh with --seed 2 / 3, via run_eor.sh)
# shipped as croprow-unet-edge16ctx4-gd4: runs/ship-gd4.sh (its INT8 file is byte-identical to this candidate's, sha256 b8f8ea96b0f6)
# round 11 (2026-12-21, twentieth session, this CPU): the shipped gd4 with a fifth of ctx4 back (0.56 g12 + 0.24 dist4 + 0.2 ctx4),
# to see whether ctx4 brings greyscale and steep pitch back without the rendered-crop gain going
edge-soup runs/gd4-30/best.pt runs/ctx4/best.pt --alpha 0.2 --out /work/cand/gdc-20/run --data ../shared/crdld --extra /work/data/pseudo1 --recalib 512
bash runs/candidates/score.sh gdc-20 /work/cand/gdc-20/run/best.pt
edge-eval ../shared/crdld/val --transform grey --model /work/cand/gdc-20/models/croprow_unet_int8.onnx --mode tiles --no-baseline \
  --out /work/cand/gdc-20/eval-val-grey --no-progress > runs/candidates/gdc-20/eval-val-grey.txt
edge-eval fixtures --model /work/cand/gdc-20/models/croprow_unet_int8.onnx --mode tiles --no-baseline --out /work/cand/gdc-20/eval-fixtures \
  --no-progress > runs/candidates/gdc-20/eval-fixtures.txt
python3 runs/candidates/compare.py runs/s16/suite-shipped/suite.json runs/candidates/{gd4-30,gdc-20}/suite/suite.json > runs/candidates/compare-gdc.txt
# not shipped (docs/experiments.md): below gd4 on val, the renders and the fixtures; greyscale +0.007 only
# round 12 (2026-12-21, twenty-first session, this CPU): a second distillation round from the shipped gd4 (runs/dist5/COMMAND.txt),
# averaged back into gd4 as dist4 was into g12
edge-soup runs/gd4-30/best.pt runs/dist5/last.pt --alpha 0.3 --out /work/cand/gd5-30/run --data ../shared/crdld --extra /work/data/pseudo1 --recalib 512
bash runs/candidates/score.sh gd5-30 /work/cand/gd5-30/run/best.pt
edge-eval fixtures --model /work/cand/gd5-30/models/croprow_unet_int8.onnx --mode tiles --no-baseline --out /work/cand/gd5-30/eval-fixtures \
  --no-progress > runs/candidates/gd5-30/eval-fixtures.txt
edge-eval ../shared/crdld/val --transform grey --model /work/cand/gd5-30/models/croprow_unet_int8.onnx --mode tiles --no-baseline \
  --out /work/cand/gd5-30/eval-val-grey --no-progress > runs/candidates/gd5-30/eval-val-grey.txt
python3 runs/candidates/compare.py runs/candidates/gd4-30/suite/suite.json runs/candidates/gd5-30/suite/suite.json > runs/candidates/compare-gd5.txt
# not shipped (docs/experiments.md): real-image mean +0.004 and row P 0.953, but rendered crops 0.822 -> 0.784 (lettuce below the baseline), fixtures 0.772 -> 0.739

# round 13 (2026-12-21, twenty-second session, this CPU): half of round 12's dist5 weight (0.85 gd4 + 0.15 dist5; dist5's own
# checkpoint had left the disk, so gd5-30 (= 0.7 gd4 + 0.3 dist5 in weight space) is averaged half and half with gd4)
edge-soup runs/gd4-30/best.pt /work/cand/gd5-30/run/best.pt --alpha 0.5 --out /work/cand/gd5-15/run --data ../shared/crdld --extra /work/data/pseudo1 --recalib 512
bash runs/candidates/score.sh gd5-15 /work/cand/gd5-15/run/best.pt
edge-eval fixtures --model /work/cand/gd5-15/models/croprow_unet_int8.onnx --mode tiles --no-baseline --out /work/cand/gd5-15/eval-fixtures \
  --no-progress > runs/candidates/gd5-15/eval-fixtures.txt
edge-eval ../shared/crdld/val --transform grey --model /work/cand/gd5-15/models/croprow_unet_int8.onnx --mode tiles --no-baseline \
  --out /work/cand/gd5-15/eval-val-grey --no-progress > runs/candidates/gd5-15/eval-val-grey.txt
python3 runs/candidates/compare.py runs/candidates/gd4-30/suite/suite.json runs/candidates/gd5-15/suite/suite.json > runs/candidates/compare-gd5-15.txt
# not shipped (docs/experiments.md): between gd4 and gd5-30 on every count (val 0.748, P 0.952; rendered 0.801, 6 off target, fixtures 0.752)

# Rounds 14-17 ran score.sh when it stopped at the suite, and then scored each candidate's fixtures and greyscale val
# with the two edge-eval lines that score.sh now ends with (same commands, same folders), so rerun as written here
# they give the same files. runs/fold1/final.pt holds the weights of the runs/fold1/last.pt they were made from.
# round 14 (2026-12-21, twenty-fourth session, the AVX-512 VNNI CPU): the fold stem (runs/fold1/COMMAND.txt: dist5's recipe,
# the net reading 512 px tiles through a 4-plane 2 x 2 stride-2 stem), alone and averaged back into gd4 as dist5 was
# (gd4 lifted to the stem as fold1 started: edge-soup's init_state with fold1's seed); the shipped gd4 rescored on this
# CPU for the comparison (runs/s24/gd4: score.sh's edge-eval and edge-suite lines on the shipped ONNX; now
# `bash runs/candidates/score.sh gd4-s25 --onnx edge/models/croprow_unet_int8.onnx`, identical to the digit, round 18)
bash runs/candidates/score.sh fold1 runs/fold1/final.pt
edge-soup runs/gd4-30/best.pt runs/fold1/final.pt --alpha 0.3 --out /work/cand/gf-30/run --data ../shared/crdld --extra /work/data/pseudo1 --recalib 512
bash runs/candidates/score.sh gf-30 /work/cand/gf-30/run/best.pt
python3 runs/candidates/compare.py runs/s24/gd4/suite/suite.json runs/candidates/fold1/suite/suite.json runs/candidates/gf-30/suite/suite.json > runs/candidates/compare-fold1.txt

# round 15 (2026-12-21, twenty-fourth session, the same CPU): the control of round 14, dist5's recipe rerun without the stem
# (runs/dist5r/COMMAND.txt), alone and averaged into gd4 as fold1 was
bash runs/candidates/score.sh dist5r runs/dist5r/last.pt
edge-soup runs/gd4-30/best.pt runs/dist5r/last.pt --alpha 0.3 --out /work/cand/gd5r-30/run --data ../shared/crdld --extra /work/data/pseudo1 --recalib 512
bash runs/candidates/score.sh gd5r-30 /work/cand/gd5r-30/run/best.pt
python3 runs/candidates/compare.py runs/s24/gd4/suite/suite.json runs/candidates/dist5r/suite/suite.json runs/candidates/fold1/suite/suite.json \
  runs/candidates/gd5r-30/suite/suite.json runs/candidates/gf-30/suite/suite.json > runs/candidates/compare-fold1-control.txt

# round 16 (2026-12-21, twenty-fourth session, the same CPU): the fold stem with the renders in the mix (runs/fold2/COMMAND.txt:
# dist3's recipe from gd4), alone and averaged into gd4
bash runs/candidates/score.sh fold2 runs/fold2/last.pt
edge-soup runs/gd4-30/best.pt runs/fold2/last.pt --alpha 0.3 --out /work/cand/gf2-30/run --data ../shared/crdld --extra /work/data/pseudo1 --recalib 512
bash runs/candidates/score.sh gf2-30 /work/cand/gf2-30/run/best.pt
python3 runs/candidates/compare.py runs/s24/gd4/suite/suite.json runs/candidates/fold1/suite/suite.json runs/candidates/fold2/suite/suite.json \
  runs/candidates/gf-30/suite/suite.json runs/candidates/gf2-30/suite/suite.json > runs/candidates/compare-fold2.txt

# round 17 (2026-12-21, twenty-fourth session, the same CPU): gd4's recipe (0.7 a render-mix parent + 0.3 a real-image
# distillation) with the two fold-stem nets as the parents: 0.7 fold2 + 0.3 fold1
edge-soup runs/fold2/last.pt runs/fold1/final.pt --alpha 0.3 --out /work/cand/ff-30/run --data ../shared/crdld --extra /work/data/pseudo1 --recalib 512
bash runs/candidates/score.sh ff-30 /work/cand/ff-30/run/best.pt
python3 runs/candidates/compare.py runs/s24/gd4/suite/suite.json runs/candidates/fold2/suite/suite.json runs/candidates/ff-30/suite/suite.json \
  > runs/candidates/compare-ff.txt

# round 18 (2026-12-21, twenty-fifth session, the same 2-core AVX-512 VNNI VM): the weight averages' BN statistics.
# score.sh now also scores the fixtures and greyscale val, and takes an exported model (--onnx) for the same-CPU
# baseline. First the greyscale drop of the averages (gf-30 0.547 against gd4 0.581, fold1 0.605):
# runs/s25/soup_bn.sh remakes gf-30 with BN kept averaged (avg) and re-estimated on 50 % greyscale views (grey50).
for v in avg grey50; do bash runs/s25/soup_bn.sh $v; done
# then the shipped gd4's own weights (0.7 g12 + 0.3 dist4 = 0.35 gen1 + 0.35 gen2 + 0.3 dist4) with the parents'
# BN statistics averaged instead of re-estimated (gd4-avg), beside the shipped model rescored by the same script
edge-soup runs/gen1/final.pt runs/gen2/final.pt --alpha 0.5 --out /work/cand/g12-avg/run --data ../shared/crdld --recalib 0
edge-soup /work/cand/g12-avg/run/best.pt runs/dist4/final.pt --alpha 0.3 --out /work/cand/gd4-avg/run --data ../shared/crdld --recalib 0
bash runs/candidates/score.sh gd4-avg /work/cand/gd4-avg/run/best.pt
bash runs/candidates/score.sh gd4-s25 --onnx edge/models/croprow_unet_int8.onnx
# and re-estimated from views drawn as the parents were trained (edge-soup --extra-share, --mount, --hard-sun, --camera)
for v in rA rB s1 s2 n2048s0 n2048s1; do bash runs/s25/bn_recipes.sh $v; done   # n2048*: 2,048 views

# round 19 (2026-12-21, twenty-fifth session, the same CPU): gd4's recipe with fold-stem parents: foldg1 (gen1's
# render recipe through the stem, runs/foldg1/COMMAND.txt) as the 0.7 parent and fold1 as the 0.3 one; BN
# re-estimated as gd4's (fgf-30), kept averaged (fgf-30avg) and re-estimated on 2,048 views (fgf-30n2048)
bash runs/s25/fold_lineage.sh
python3 runs/candidates/compare.py runs/candidates/gd4-s25/suite/suite.json runs/candidates/{foldg1,fgf-30,fgf-30avg,fgf-30n2048}/suite/suite.json \
  > runs/candidates/compare-fgf.txt

# round 19, full suite (2026-12-22, twenty-sixth session, the same CPU): fgf-30n2048 exported as a shipped model is
# (--calib-n 200) and the shipped gd4, all 237 val images per condition, one after the other
bash runs/s26/fullsuite.sh
python3 runs/candidates/compare.py /work/cand/gd4-s25/suite-full/suite.json /work/cand/fgf-30n2048/suite-full/suite.json \
  > runs/s26/compare-fgf-full.txt

# (the fold parents runs/{fold1,foldg1,foldg2}/final.pt used by rounds 15-20 left the tree after round 20:
#  for r in fold1 foldg1 foldg2; do git show ab4163f:runs/$r/final.pt > runs/$r/final.pt; done)
# round 20 (2026-12-22, twenty-sixth session, the same CPU): gd4's whole recipe with fold parents: the second render
# parent foldg2 (runs/foldg2/COMMAND.txt, gen2's recipe through the stem), 0.7 x (foldg1 + foldg2) / 2 + 0.3 fold1
bash runs/s26/fold_lineage2.sh
bash runs/candidates/score.sh foldg2 runs/foldg2/final.pt   # ran on last.pt: the same weights
# round 20b: the two lineages half and half (0.5 gd4 + 0.5 fggf-30n2048; BN on 2,048 views, and averaged)
bash runs/s26/mix.sh
python3 runs/candidates/compare.py runs/candidates/gd4-s25/suite/suite.json \
  runs/candidates/{foldg2,fgf-30n2048,fggf-30n2048,fggf-30n512,gdx-50n2048,gdx-50avg}/suite/suite.json > runs/candidates/compare-fggf.txt

# round 21 (2026-12-24, twenty-seventh session, the same kind of CPU; a fresh VM: pseudo-labels and renders rebuilt as
# round 1 made them, 226 and 956, and the shipped gd4 rescored to the digit of gd4-s25: val 0.747 / 0.951 / 0.968 /
# 0.992 / 1.03 deg). The `sparse` render profile (young, gappy sugar beet among stones and weeds, mostly hard sun):
edge-render-set --out /work/data/render-sparse1 --profile sparse --seed 1 --start 0 --count 300
edge-render-set --out /work/data/render-sparse1 --profile sparse --seed 1 --start 300 --count 600
# sparse1 = foldg2's recipe and seed with those frames in the extra pool (runs/sparse1/COMMAND.txt); foldg2 is its control
bash runs/candidates/score.sh sparse1 runs/sparse1/last.pt
bash runs/candidates/score.sh sparse1-e5 runs/sparse1/best.pt
# round 20's fold-lineage soup with sparse1 in foldg2's place: fgsf-30n2048 / n512 (fggf-30n2048 / n512's counterparts)
for r in fold1 foldg1; do git show ab4163f:runs/$r/final.pt > runs/$r/final.pt; done
bash runs/s27/sparse_lineage.sh
python3 runs/candidates/compare.py runs/candidates/gd4-s25/suite/suite.json \
  runs/candidates/{foldg2,sparse1,sparse1-e5,fggf-30n2048,fggf-30n512,fgsf-30n2048,fgsf-30n512}/suite/suite.json > runs/candidates/compare-fgsf.txt
python runs/s26/centre_angle_tail.py gd4-s25 sparse1 sparse1-e5 fgsf-30n2048 fgsf-30n512 > runs/s27/centre-angle-tail.txt
# sparse1 on the full suite, exported as a shipped model is (--calib-n 200); gd4's is runs/s26/suite-full-gd4-s25
bash runs/s27/fullsuite.sh sparse1 runs/sparse1/last.pt
# sparse2 = foldg1's recipe and seed with the same sparse frames (runs/sparse2/COMMAND.txt); foldg1 is its control
bash runs/candidates/score.sh sparse2 runs/sparse2/last.pt
python3 runs/candidates/compare.py runs/candidates/gd4-s25/suite/suite.json \
  runs/candidates/{foldg1,sparse2,foldg2,sparse1}/suite/suite.json > runs/candidates/compare-sparse.txt
# sparse1's closed loop, seed 1 of the ship grid, on its ship export (what runs/ship-gd4.sh step 4 does for a new model)
PYTHONPATH=$PWD SIM_EXTRA="--model /work/cand/sparse1/ship-models/croprow_unet_int8.onnx" runs/sim/ship_grid.sh sp1s 1
# seeds 2 and 3 of both headland runs for sparse1 (after seed 1's curved headland failed): all four pass
# (ran as the loop that runs/sim/headland_seeds.sh, written in round 22, now holds)
PYTHONPATH=$PWD runs/sim/headland_seeds.sh sp1s /work/cand/sparse1/ship-models/croprow_unet_int8.onnx 2 3
python runs/sim/ship_summary.py sp1s gd4s30 > runs/s27/sim-summary-sp1s.md

# round 22 (2026-12-24, twenty-eighth session, a fresh 2-core VM; pseudo-labels, dr and sparse renders rebuilt as
# rounds 1 and 21 made them: 226, 956, 600; the shipped gd4 rescored: val to the digit of gd4-s25, suite within 1e-5)
bash runs/candidates/score.sh gd4-s28 --onnx edge/models/croprow_unet_int8.onnx
# the `headland` render profile (dr fields whose rows end 0.5-12 m ahead, labels stopping at the last plant)
edge-render-set --out /work/data/render-headland1 --profile headland --seed 1 --start 0 --count 200
edge-render-set --out /work/data/render-headland1 --profile headland --seed 1 --start 200 --count 400
# ends1 = sparse1's recipe and seed with those 376 frames in the extra pool (runs/ends1/COMMAND.txt); sparse1 is its
# control. First checks: the round score, then the ship export through the curved headland that sparse1 failed
bash runs/s28/first_checks.sh ends1 runs/ends1/last.pt
python3 runs/candidates/compare.py runs/candidates/gd4-s28/suite/suite.json \
  runs/candidates/{sparse1,ends1}/suite/suite.json > runs/candidates/compare-ends.txt
# does a mask stop at the last plant? held-out headland renders (seed 2), the ship exports (--calib-n 200, as
# first_checks.sh makes them; foldg2's and sparse1's from their final.pt the same way)
git show ab4163f:runs/foldg2/final.pt > runs/foldg2/final.pt
for r in foldg2 sparse1; do
  edge-export runs/$r/final.pt --out /work/cand/$r/ship-models --calib ../shared/crdld/unlabelled/image --calib-n 200 \
    --val ../shared/crdld/val --name $r > /work/cand/$r-export.json
done
python runs/candidates/row_end_leak.py --frames 40 gd4=edge/models/croprow_unet_int8.onnx \
  $(for r in foldg2 sparse1 ends1; do echo $r=/work/cand/$r/ship-models/croprow_unet_int8.onnx; done)
# ends2 = sparse1 fine-tuned with 953 headland frames (runs/ends2/COMMAND.txt); sparse1's weights are in history only
git show 1585c0c:runs/sparse1/final.pt > runs/sparse1/final.pt
edge-render-set --out /work/data/render-headland1 --profile headland --seed 1 --start 400 --count 700
edge-render-set --out /work/data/render-headland1 --profile headland --seed 1 --start 700 --count 1000
bash runs/s28/first_checks.sh ends2 runs/ends2/last.pt
# ends2's headland seeds 1-3 (radius 0) and 2-3 (radius 30) on its ship export: all pass
# (ran as one run_eor.sh list; headland_seeds.sh gives the same runs: r30-s1's JSON from first_checks.sh is skipped)
PYTHONPATH=$PWD runs/sim/headland_seeds.sh ends2 /work/cand/ends2/ship-models/croprow_unet_int8.onnx 1 2 3
python runs/sim/ship_summary.py ends2 gd4s30 > runs/s28/sim-summary-ends2.md
python runs/candidates/row_end_leak.py --frames 40 gd4=edge/models/croprow_unet_int8.onnx \
  $(for r in foldg2 sparse1 ends1 ends2; do echo $r=/work/cand/$r/ship-models/croprow_unet_int8.onnx; done) > runs/s28/row-end-leak.txt
# round 22b: 0.5 gd4 + 0.5 sparse1 (gds-50n2048), its first checks and row-end leak
bash runs/s28/mix_sparse.sh
python3 runs/candidates/compare.py runs/candidates/gd4-s28/suite/suite.json \
  runs/candidates/{sparse1,ends1,ends2,gds-50n2048}/suite/suite.json > runs/candidates/compare-ends.txt
python runs/s28/headland_masks.py gd4=edge/models/croprow_unet_int8.onnx \
  $(for r in sparse1 ends1 gds-50n2048; do echo $r=/work/cand/$r/ship-models/croprow_unet_int8.onnx; done) > runs/s28/headland-masks.txt
# gds-50n2048 on the full suite (exported as a shipped model is) and seed 1 of the closed-loop ship grid (a copy of
# its ship export, so the suite's re-export cannot change the file under the runs)
cp /work/cand/gds-50n2048/ship-models/croprow_unet_int8.onnx /work/cand/gds-grid.onnx
bash runs/s27/fullsuite.sh gds-50n2048 /work/cand/gds-50n2048/run/best.pt runs/s28 &
PYTHONPATH=$PWD SIM_EXTRA="--model /work/cand/gds-grid.onnx" runs/sim/ship_grid.sh gdss 1 &
wait
# seeds 2 and 3 of both headland runs for gds-50n2048 (all four pass), then the summary beside gd4's
PYTHONPATH=$PWD runs/sim/headland_seeds.sh gdss /work/cand/gds-grid.onnx 2 3
python runs/sim/ship_summary.py gdss gd4s30 > runs/s28/sim-summary-gdss.md
# the row-end leak of the shipped gd4 as score.sh now records it
python runs/candidates/row_end_leak.py --frames 40 gd4-s28=edge/models/croprow_unet_int8.onnx > runs/candidates/gd4-s28/row-end-leak.txt
# round 23 (twenty-ninth session, 2026-12-24): (a) 0.3 gd4 + 0.7 sparse1 (gds-70n2048), first checks;
# (b) sparse1's recipe and seed without the fold stem (sparse3, runs/sparse3/COMMAND.txt), its last and best epochs
git show 1585c0c:runs/sparse1/final.pt > runs/sparse1/final.pt
bash runs/s29/mix_sparse70.sh
bash <(grep -v '^#' runs/sparse3/COMMAND.txt)   # the training run (background; wait for its 6 epochs)
bash runs/candidates/score.sh sparse3 runs/sparse3/last.pt
bash runs/candidates/score.sh sparse3-e3 runs/sparse3/best.pt
bash runs/s29/mix_sparse3.sh     # (c) 0.5 gd4 + 0.5 sparse3-e3, one architecture (gd3-50n2048)
bash runs/s29/gds_avg.sh         # (d) gds-50n2048's weights with the parents' BN statistics averaged (gds-50avg)
python3 runs/candidates/compare.py runs/candidates/gd4-s28/suite/suite.json \
  runs/candidates/{gds-50n2048,sparse1,gds-70n2048,sparse3,sparse3-e3,gd3-50n2048,gds-50avg}/suite/suite.json > runs/s29/compare-round23.txt
# (e) gds-50avg's ship checks that fit the session: full suite beside seed 1 of the closed-loop grid, and the cost
bash runs/s29/gds_avg_ship_checks.sh
python runs/candidates/infer_ab.py edge/models/croprow_unet_int8.onnx /work/cand/gdsavg-grid.onnx > runs/s29/infer-ab-gdsa.txt
# (f) seeds 2 and 3 of the ship grid for gds-50avg's ship export (both seeds at once; each seed's second list was
# restarted with the curved runs first, runs/s29/gds_avg_seeds23_prio.sh), then shipped by runs/ship-gds.sh
bash runs/s29/gds_avg_seeds23.sh
bash runs/s29/gds_avg_seeds23_prio.sh
bash runs/ship-gds.sh
# round 24 (thirtieth session, 2026-12-24): two fine-tunes of the shipped gds and three averages with it, BN
# statistics averaged (runs/candidates/mix.sh); (a) sparse4 = sparse1's recipe from gds, (b) fold3 = fold1's
# distillation recipe from gds, taught by it
bash <(grep -v '^#' runs/sparse4/COMMAND.txt)   # the training run (background; wait for its 6 epochs)
bash runs/s30/round24a.sh                       # sparse4 scored, gds2-50avg = 0.5 gds + 0.5 sparse4
bash <(grep -v '^#' runs/fold3/COMMAND.txt)     # the training run (background; wait for its 4 epochs)
bash runs/s30/round24b.sh                       # fold3 scored, gdf3-50avg, gdsf-50avg; runs/s30/compare-round24.txt
bash runs/s30/round24c.sh                       # layer-wise mixes lmFS, lmSF; runs/s30/compare-round24c.txt
# the paper-size U-Net against the shipped model in one run (README's speed ratio), quiet machine
edge-bench --replay fixtures/ --frames 60 --compare paper --json runs/s30/bench-compare-paper.json --no-progress > runs/s30/bench-compare-paper.txt
# round 25 (thirtieth session): two specialists taught into one net (edge-train --extra-teacher), from gds
bash <(grep -v '^#' runs/amal1/COMMAND.txt)     # the training run (background; wait for its 4 epochs)
bash runs/s30/round25.sh                        # amal1 scored, gda1-50avg; runs/s30/compare-round25.txt
# round 26 (thirty-first session, 2026-12-24): noisy-student self-training, CRDLD's 500 unlabelled frames taught by
# gds alone (edge-train --unlabelled, new); noisy1 = fold3's recipe + them (its control: fold3), noisy2 = fold2's
# recipe from gds with sparse4's render pool + them
bash runs/s31/round26.sh                        # waits for noisy1 (bash <(grep -v '^#' runs/noisy1/COMMAND.txt)), starts noisy2, scores both and their half soups with gds; runs/s31/compare-round26.txt
python runs/candidates/weights_only.py runs/noisy2/best.pt /work/cand/parents/noisy2-e2.pt
bash runs/candidates/score.sh noisy2-e2 /work/cand/parents/noisy2-e2.pt   # noisy2's best.pt (epoch 2)
bash runs/s31/round26c.sh                       # probability ensembles ens-gfs (gds + fold3 + sparse4), ens-fs; runs/s31/compare-round26c.txt
# round 27 (thirty-second session, 2026-12-25): the levers one at a time from ctx4 (abl-base is the control;
# abl-render, abl-pseudo, abl-aug, abl-distill, abl-all each add one lever or all three), then ctx4 itself scored
bash runs/s32/round27.sh                        # abl-base, abl-render, abl-pseudo, abl-aug: trained and scored
bash runs/s32/round27b.sh                       # abl-distill, abl-all, then ctx4-s32 (score.sh on runs/ctx4/best.pt)
python3 runs/s32/lever_table.py abl-base abl-render abl-pseudo abl-aug abl-distill abl-all ctx4-s32 > runs/s32/lever-table.md
python3 runs/candidates/compare.py runs/candidates/abl-base/suite/suite.json \
  runs/candidates/{abl-render,abl-pseudo,abl-aug,abl-distill,abl-all,ctx4-s32}/suite/suite.json > runs/s32/compare-round27.txt
# round 28 (thirty-second session): round 27's best real-image lever (pseudo-labels alone) on the shipped gds
bash <(grep -v '^#' runs/gdp1/COMMAND.txt)     # the training run (background; 4 epochs)
bash runs/s32/round28.sh                        # gdp1 and gdp1-50avg (0.5 gds + 0.5 gdp1, BN averaged) scored
bash runs/s27/fullsuite.sh gdp1-50avg /work/cand/gdp1-50avg/run/best.pt runs/s32
python3 runs/candidates/compare.py runs/s29/suite-full-gds-50avg/suite.json runs/s32/suite-full-gdp1-50avg/suite.json > runs/s32/compare-full-gdp1-50avg.txt
# round 29 (thirty-third session, 2026-12-25): CRDLD's train labels redrawn through one vanishing point
# (export/refit.py, new) as a lever, in three recipes against a control each (gdr1 / gdp1, gdr2 / gdq2,
# abl-refit / abl-base), and soups
python -m export.refit --data ../shared/crdld --out /work/data/crdld-refit   # 389 of 747 labels redrawn
bash <(grep -v '^#' runs/gdr1/COMMAND.txt)     # the training run (background; 4 epochs)
bash runs/s33/round29.sh                        # gdr1, gdr1-50avg scored; compare-round29.txt
bash <(grep -v '^#' runs/gdr2/COMMAND.txt)     # the training run (background; 4 epochs)
bash runs/s33/round29b.sh                       # gdr2, gdr2-50avg scored; then trains (runs/gdq2/COMMAND.txt) and scores gdq2
bash runs/s33/round29c.sh                       # gdr12-50avg (gdr1 + gdr2), gdr2-e2 (gdr2's best.pt)
bash runs/s33/round29d.sh                       # abl-refit (round 27's abl-base on the redrawn labels), trained and scored
bash runs/s33/round29e.sh                       # gdr1q2-50avg (gdr1 + gdq2), gdr1q2r2-avg (with gdr2, a third each)
python runs/s33/grey_contrast_probe.py ../shared/crdld/val /work/tmp/grey-probe 80   # round 29f: mono frames, contrast
for n in grey clahe stretch; do edge-eval /work/tmp/grey-probe/$n --mode tiles --no-baseline --out /work/tmp/grey-probe/eval-$n --no-progress; done
# round 30 (thirty-third session): pseudo-labels made by gdr1 (round 29's best val) in gdq2's recipe
python -m export.pseudo --data ../shared/crdld/unlabelled --out /work/data/pseudo2 --model /work/cand/gdr1/models/croprow_unet_int8.onnx
bash <(grep -v '^#' runs/gdp3/COMMAND.txt)     # the training run (background; 4 epochs)
bash runs/s33/round30.sh                        # gdp3, gdp3-50avg scored; compare-round30.txt
# round 31 (thirty-fourth session, 2026-12-25): round 29's refit in its two halves, each in gdr1's recipe
python -m export.refit --data ../shared/crdld --out /work/data/crdld-own-border --lines own --extent border  # 747 of 747
python -m export.refit --data ../shared/crdld --out /work/data/crdld-meet-drawn --lines meet --extent drawn  # 386 of 747
bash runs/s34/round31.sh                        # trains gde1, gdm1 one after the other; scores them and their soups
# the suite's held-out crops (crop:onion, crop:brassica) for scored candidates; side-row placement
bash runs/s34/heldout.sh gds-50avg ctx4-s32 abl-base abl-render abl-pseudo abl-aug abl-all abl-refit gdp1 gdr1 gdq2 gdr2 fold3 sparse4 ends2
python runs/s34/side_offset_eval.py gds=edge/models/croprow_unet_int8.onnx ctx4=/work/cand/ctx4-s32/models/croprow_unet_int8.onnx \
  abl-base=/work/cand/abl-base/models/croprow_unet_int8.onnx abl-render=/work/cand/abl-render/models/croprow_unet_int8.onnx > runs/s34/side-offset-eval.txt
# round 32: the renders' rows labelled at the crops' mean leaf height (the same images), in gdq2's recipe
edge-render-set --out /work/data/render-dr1-canopy --profile dr --seed 1 --label-height canopy --labels-from /work/data/render-dr1
edge-render-set --out /work/data/render-sparse1-canopy --profile sparse --seed 1 --label-height canopy --labels-from /work/data/render-sparse1
bash runs/s34/round32.sh                        # trains gdc1, scores it and gdc1-50avg, held-out crops
bash runs/s34/canopy_eval.sh gds=edge/models/croprow_unet_int8.onnx gdq2=/work/cand/gdq2/models/croprow_unet_int8.onnx \
  abl-base=/work/cand/abl-base/models/croprow_unet_int8.onnx abl-render=/work/cand/abl-render/models/croprow_unet_int8.onnx > runs/s34/canopy-eval.txt
python runs/s34/side_offset_eval.py gdq2=/work/cand/gdq2/models/croprow_unet_int8.onnx gdc1=/work/cand/gdc1/models/croprow_unet_int8.onnx >> runs/s34/side-offset-eval.txt
# round 33: both label changes together (gdm1's CRDLD labels, gdc1's renders)
bash runs/s34/round33.sh                        # trains gdmc1, scores it and gdmc1-50avg, held-out crops, canopy eval
# round 34: the shipped recipe (sparse1's fine-tune, then the half soup with gd4) on gdm1's refitted labels
bash runs/s34/round34.sh                        # trains sparsem1, scores it and gdsm-50avg, held-out crops, canopy eval
# round 35: renders on a real field's surface (export.retone: half of each rendered set re-toned from CRDLD train)
python -m export.retone --data /work/data/render-dr1 --ref ../shared/crdld/train --out /work/data/render-dr1-tone --share 0.5 --seed 1
python -m export.retone --data /work/data/render-sparse1 --ref ../shared/crdld/train --out /work/data/render-sparse1-tone --share 0.5 --seed 1
bash runs/s35/round35.sh                        # trains sparset1, scores it and gdst-50avg, held-out crops, surface eval
bash runs/s35/surface_eval.sh gds-50avg=edge/models/croprow_unet_int8.onnx > runs/s35/surface-eval-gds.txt
edge-suite ../shared/crdld/val --rendered 20 --render-dir /work/data/suite-render --out runs/s35/suite-full-gds   # + soil:*
S=/work/cand; bash runs/s35/soil.sh sparset1=$S/sparset1/models/croprow_unet_int8.onnx \
  sparse1=$S/sparse1/ship-models/croprow_unet_int8.onnx gdst-50avg=$S/gdst-50avg/models/croprow_unet_int8.onnx \
  gdm1=$S/gdm1/models/croprow_unet_int8.onnx
python3 runs/candidates/compare.py runs/s35/suite-full-gds/suite.json runs/candidates/{sparse1,sparset1,gdst-50avg,gdm1}/suite-soil/suite.json > runs/s35/soil-round35.txt
# round 35 probe: a colour correction before the shipped model (grey world; CRDLD train's mean colour)
WB=grey python runs/s35/greyworld_probe.py runs/s35/suite-full-gds-greyworld
WB=ref python runs/s35/greyworld_probe.py runs/s35/suite-gds-refwb clean,wb-warm,wb-cool,dusk,render:lettuce,soil:lettuce,soil:maize
python3 runs/candidates/compare.py runs/s35/suite-full-gds/suite.json runs/s35/suite-full-gds-greyworld/suite.json > runs/s35/compare-greyworld.txt
# round 35 probe: the grey-world correction trained in (gdq2's recipe), scored with it before the model
bash <(grep -v '^#' runs/gdqg/COMMAND.txt)
bash runs/s35/gdqg_score.sh
# round 36 probe: a white balance measured on the soil alone, before the shipped model (no gate; gate 1.2)
python runs/s36/soilwb_probe.py runs/s36/soilwb/suite "$(cat runs/s36/colour-conds.txt)"
GATE=1.2 python runs/s36/soilwb_probe.py runs/s36/soilwb-gate12/suite clean,dusk,underexposed,wb-warm,wb-cool,render:maize,render:lettuce,render:beet-late,render:wide-canopy,render:narrow-rows,render:dense-weeds,render:other-cameras,soil:maize,soil:lettuce,soil:beet-late,soil:wide-canopy,soil:narrow-rows,soil:dense-weeds,soil:other-cameras,crop:onion,crop:brassica
python3 runs/candidates/compare.py runs/s35/suite-full-gds/suite.json runs/s36/soilwb/suite/suite.json runs/s36/soilwb-gate12/suite/suite.json > runs/s36/compare-soilwb.txt
# round 36: a mono-camera model on the fold stem (gdm1's recipe, every view grey), INT8 calibrated on grey frames
bash <(grep -v '^#' runs/monom1/COMMAND.txt)
python runs/s36/grey_val_iou.py runs/gds-50/best.pt /work/cand/parents/gdm1.pt
python - <<'P'   # the unlabelled frames made grey, for the mono model's INT8 calibration
import cv2; from pathlib import Path
d = Path('/work/data/unlabelled-grey'); d.mkdir(exist_ok=True)
for p in sorted(Path('../shared/crdld/unlabelled/image').iterdir()):
    im = cv2.imread(str(p))
    if im is not None:
        cv2.imwrite(str(d / (p.stem + '.png')), cv2.cvtColor(cv2.cvtColor(im, cv2.COLOR_BGR2GRAY), cv2.COLOR_GRAY2BGR))
P
edge-export runs/monom1/best.pt --out /work/cand/monom1/models --calib /work/data/unlabelled-grey --val ../shared/crdld/val --val-limit 20 --name monom1 > runs/candidates/monom1/export.txt
edge-eval ../shared/crdld/val --transform grey --model /work/cand/monom1/models/croprow_unet_int8.onnx --mode tiles --no-baseline --out /work/cand/monom1/eval-val-grey --no-progress > runs/candidates/monom1/eval-val-grey.txt
edge-suite ../shared/crdld/val --out runs/candidates/monom1/suite-grey --conditions clean,greyscale,nir-like --rendered 0 --model /work/cand/monom1/models/croprow_unet_int8.onnx --no-progress
bash runs/candidates/score.sh monom1 --onnx /work/cand/monom1/models/croprow_unet_int8.onnx
bash runs/s35/soil.sh monom1=/work/cand/monom1/models/croprow_unet_int8.onnx
python3 runs/candidates/compare.py runs/candidates/gds-50avg/suite/suite.json runs/candidates/gdm1/suite/suite.json runs/candidates/monom1/suite/suite.json > runs/s36/compare-monom1.txt
# round 36 probe: every suite frame made grey (a mono camera on the other crops), gds, gdm1, monom1
for m in gds=edge/models/croprow_unet_int8.onnx gdm1=/work/cand/gdm1/models/croprow_unet_int8.onnx monom1=/work/cand/monom1/models/croprow_unet_int8.onnx; do
  python runs/s36/grey_probe.py runs/s36/grey-${m%%=*}/suite "$(cat runs/s36/grey-conds.txt)" --model ${m#*=}; done
python3 runs/candidates/compare.py runs/s36/grey-{gds,gdm1,monom1}/suite/suite.json > runs/s36/compare-grey.txt
# round 36 soup: 0.7 gds + 0.3 monom1, BN averaged
bash runs/candidates/mix.sh gdmo-30avg runs/gds-50/best.pt runs/monom1/best.pt 0.3 0
bash runs/s35/soil.sh gdmo-30avg=/work/cand/gdmo-30avg/models/croprow_unet_int8.onnx
python3 runs/candidates/compare.py runs/candidates/gds-50avg/suite/suite.json runs/candidates/monom1/suite/suite.json runs/candidates/gdmo-30avg/suite/suite.json > runs/s36/compare-gdmo.txt
# round 36 analysis: where lettuce on real soil is lost; a lower rows threshold (runs/s36/threshold-share.txt has its commands)
python runs/s36/lettuce_rows.py lettuce --real-soil > runs/s36/lettuce-rows.txt; python runs/s36/lettuce_rows.py lettuce >> runs/s36/lettuce-rows.txt
# round 36: CRDLD views grey, renders in colour (edge-train --extra-grey); on the hand labels, then on gdm1's
bash runs/s36/round36.sh       # waits for gdgc1 (bash <(grep -v '^#' runs/gdgc1/COMMAND.txt)), scores it and its half soup with gds
bash runs/s36/round36b.sh      # trains gdgcm1, scores it and its half soup with gds
python3 runs/s32/lever_table.py gds-50avg gdq2 gdgc1 gdgc1-50avg gdgcm1 gdgcm1-50avg monom1 gdmo-30avg > runs/s36/lever-table-round36.md
