"""Round 35 probe: a colour correction before the model, the shipped model and pipeline otherwise unchanged.

    WB=grey python runs/s35/greyworld_probe.py OUT [CONDITIONS]      (repository root, venv active)

edge-suite on ../shared/crdld/val (the 20-frame rendered sets from /work/data/suite-render) with every image,
after its condition, given per-channel gains (clipped to 0.6-1.6) before the model and the baseline see it:
WB=grey makes the three channel means equal (grey world), WB=ref matches them to CRDLD train's mean colour
(nearly grey: BGR 113.9, 113.5, 111.4), WB=none changes nothing; SUITE_ARGS adds edge-suite options (e.g. '--limit 20 --model M.onnx').
runs/s35/suite-full-gds-greyworld is
WB=grey over every condition; runs/s35/compare-greyworld.txt sets it beside runs/s35/suite-full-gds.
"""
import os, sys
from pathlib import Path
import numpy as np, cv2
from lab import suite
from lab.evaluate import Evaluator

mode = os.environ['WB']
REF = None
if mode == 'ref':
    from export.data import list_pairs
    ims = [cv2.resize(cv2.imread(str(p)), (512, 512)) for p, _ in list_pairs(Path('../shared/crdld/train'))[::5]]
    REF = np.mean([im.reshape(-1, 3).mean(0) for im in ims], axis=0)
    print('ref mean BGR', REF, file=sys.stderr)
orig = Evaluator.predict
def predict(self, bgr, *a, **k):
    if mode != 'none':
        m = bgr.reshape(-1, 3).astype(np.float32).mean(0) + 1e-3
        target = m.mean() if mode == 'grey' else REF * (m.sum() / REF.sum())
        g = np.clip(target / m, 0.6, 1.6)
        bgr = np.clip(bgr.astype(np.float32) * g, 0, 255).astype(np.uint8)
    return orig(self, bgr, *a, **k)
Evaluator.predict = predict
conds = (['--conditions', sys.argv[2]] if len(sys.argv) > 2 else []) + os.environ.get('SUITE_ARGS', '').split()
sys.exit(suite.main(['../shared/crdld/val', '--out', sys.argv[1], *conds, '--rendered', '20',
                     '--render-dir', '/work/data/suite-render', '--no-progress']))
