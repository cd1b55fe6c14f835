"""Greyscale-val IoU of checkpoints, as edge-train --val-transform grey measures it (export.train.evaluate: the
whole val image resized to the net's input, luma only; best of thresholds 0.3-0.7).

    python runs/s36/grey_val_iou.py CKPT [CKPT ...]      (repository root, venv active)
"""
import sys
from pathlib import Path

import numpy as np
import torch

from export.conditions import greyscale
from export.data import load_split
from export.model import load_net
from export.train import evaluate

torch.set_num_threads(2)
imgs, labs = load_split(Path("../shared/crdld/val"))
grey = np.stack([greyscale(im) for im in imgs])
for ck in sys.argv[1:]:
    net, _ = load_net(Path(ck))
    with torch.no_grad():
        g = evaluate(net, grey, labs, net.spec.input_size, "bce_dice", 3.0)
        c = evaluate(net, imgs, labs, net.spec.input_size, "bce_dice", 3.0)
    print(f"{ck}: grey val IoU {g['val_iou']:.4f} (t {g['val_threshold']}), colour val IoU {c['val_iou']:.4f} (t {c['val_threshold']})")
