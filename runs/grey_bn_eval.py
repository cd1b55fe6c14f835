"""Colour- and greyscale-val IoU of a checkpoint with its BN statistics re-estimated on training views of a
given greyscale share (AdaBN: is the grey gap the BN statistics?; issue 15). No weight changes.

    python runs/grey_bn_eval.py CKPT SHARE [SHARE ...]     # e.g. runs/gd4-30/best.pt 0.3 1.0
"""

from __future__ import annotations

import copy
import sys
from pathlib import Path

import numpy as np
import torch

from export.conditions import greyscale
from export.data import AugmentSpec, load_split
from export.model import load_net
from export.soup import recalibrate_bn
from export.train import evaluate


def main() -> int:
    torch.set_num_threads(1)
    net = load_net(Path(sys.argv[1]))[0]
    size = net.spec.input_size
    tr, tl = load_split(Path("../shared/crdld/train"))
    va, vl = load_split(Path("../shared/crdld/val"))
    vg = np.stack([greyscale(i) for i in va])
    g0 = evaluate(net, vg, vl, size, "bce_dice", 3.0)
    print(f"as trained: grey IoU {g0['val_iou']:.4f} (thr {g0['val_threshold']})", flush=True)
    for share in [float(x) for x in sys.argv[2:]]:
        n = copy.deepcopy(net)
        recalibrate_bn(n, tr, tl, 512, AugmentSpec(out_size=size, grey=share), seed=0)
        c = evaluate(n, va, vl, size, "bce_dice", 3.0)
        g = evaluate(n, vg, vl, size, "bce_dice", 3.0)
        print(f"BN from {share:.0%} grey views: colour IoU {c['val_iou']:.4f} (thr {c['val_threshold']}), "
              f"grey IoU {g['val_iou']:.4f} (thr {g['val_threshold']})", flush=True)
    return 0


if __name__ == "__main__":
    sys.exit(main())
