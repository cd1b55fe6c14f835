#!/bin/bash
# Issue 15, thirtieth session, round 24c: layer-wise mixes of round 24's two half-and-half averages, to see where
# each direction's gain lives: lmFS = encoder of gdf3-50avg (the distilled direction) + decoder of gds2-50avg (the
# render direction), lmSF the other way round. Repository root, venv active; after round24b.sh.
set -euo pipefail
python runs/s30/layer_mix.py /work/cand/gdf3-50avg/run/best.pt /work/cand/gds2-50avg/run/best.pt /work/cand/lmFS/run/best.pt
bash runs/candidates/score.sh lmFS /work/cand/lmFS/run/best.pt
python runs/s30/layer_mix.py /work/cand/gds2-50avg/run/best.pt /work/cand/gdf3-50avg/run/best.pt /work/cand/lmSF/run/best.pt
bash runs/candidates/score.sh lmSF /work/cand/lmSF/run/best.pt
python3 runs/candidates/compare.py runs/candidates/gds-50avg/suite/suite.json \
  runs/candidates/{gds2-50avg,gdf3-50avg,gdsf-50avg,lmFS,lmSF}/suite/suite.json > runs/s30/compare-round24c.txt
