#!/bin/bash
# Issue 15, thirtieth session, round 24a: sparse4 (runs/sparse4/COMMAND.txt: sparse1's recipe from the shipped gds)
# scored at its last epoch (as sparse1 was), and averaged back into gds half and half with the BN statistics
# averaged (gds's own recipe one step on: `gds2-50avg`). Repository root, venv active.
set -euo pipefail
python - <<'PY'
import torch  # the last epoch's weights without the optimiser (as runs/sparse1/final.pt)
c = torch.load("runs/sparse4/last.pt", map_location="cpu", weights_only=False)
torch.save({k: v for k, v in c.items() if k != "optim"}, "/work/cand/parents/sparse4.pt")
print(sorted(c), c["epoch"])
PY
bash runs/candidates/score.sh sparse4 /work/cand/parents/sparse4.pt
bash runs/candidates/mix.sh gds2-50avg runs/gds-50/best.pt /work/cand/parents/sparse4.pt 0.5 0
