"""Issue 15, item 4 check before any training: what would full-size tiles cost? (twenty-second session)

The shipped net sees each 512 px tile area-resized to 256 px. A space-to-depth stem (``pixel_unshuffle``
by 2, the first convolution widened from 3 to 12 input planes) would let the same net read every pixel
of the tile at nearly the same convolution cost. Lifted from the shipped checkpoint (each colour's first-
layer weight copied to its 4 sub-pixel planes, / 4) it computes exactly the shipped net on the 2 x 2 block
means, i.e. the runtime's INTER_AREA resize. This script builds that lifted net, checks the identity,
exports it to fp32 ONNX and INT8 (the project's exporter settings and quantiser, calibration views at
512 px) and times it against the shipped INT8 model, interleaved in one process, with the runtime's
preprocessing (``edge.inference.preprocess_into``, which also resizes the 256 model's tiles):

    python runs/s2_stem_cost.py runs/gd4-30/best.pt edge/models/croprow_unet_int8.onnx /work/cand/s2lift --calib ../shared/crdld/unlabelled/image

``OUT/croprow_unet_int8.onnx`` gets a model card (the shipped one's threshold) so that ``edge-bench --model``
runs it in the whole pipeline.
"""

from __future__ import annotations

import argparse
import copy
import json
import sys
import time
from pathlib import Path

import numpy as np
import torch
import torch.nn.functional as F
from torch import nn

from edge.inference import RowModel, preprocess_into
from export.model import ProbabilityHead, load_net
from export.onnx_export import calibration_views, export_module, quantize_int8


class _Stem(nn.Module):
    """``net`` behind a 2 x 2 space-to-depth fold, its first convolution lifted to the 12 planes."""

    def __init__(self, net: nn.Module) -> None:
        super().__init__()
        conv = net.down[0][0]
        wide = nn.Conv2d(12, conv.out_channels, 3, padding=1, bias=False)
        with torch.no_grad():  # pixel_unshuffle puts colour c's sub-pixels at channels 4c .. 4c + 3
            wide.weight.copy_(conv.weight.repeat_interleave(4, dim=1) / 4.0)
        net.down[0][0] = wide
        self.net = net

    def forward(self, x: torch.Tensor) -> torch.Tensor:
        return self.net(F.pixel_unshuffle(x, 2))


def main() -> int:
    ap = argparse.ArgumentParser()
    ap.add_argument("checkpoint", type=Path)
    ap.add_argument("shipped", type=Path, help="the shipped INT8 model, timed beside the lifted one")
    ap.add_argument("out", type=Path)
    ap.add_argument("--calib", type=Path, required=True)
    ap.add_argument("--calib-n", type=int, default=200)
    ap.add_argument("--rounds", type=int, default=40)
    a = ap.parse_args()
    torch.set_num_threads(2)
    base = load_net(a.checkpoint)[0]
    lifted = _Stem(copy.deepcopy(base)).eval()
    x = torch.rand(2, 3, 512, 512)
    with torch.no_grad():
        diff = float((lifted(x) - base(F.avg_pool2d(x, 2))).abs().max())
    print(f"lifted net vs the checkpoint on 2 x 2 block means: max |logit diff| {diff:.2e}")
    a.out.mkdir(parents=True, exist_ok=True)
    fp32, int8 = a.out / "croprow_unet_fp32.onnx", a.out / "croprow_unet_int8.onnx"
    export_module(ProbabilityHead(lifted).eval(), 512, fp32)  # the project's exporter settings
    quantize_int8(fp32, int8, calibration_views(a.calib, 512, a.calib_n), 512)
    card = json.loads((a.shipped.parent / "model_card.json").read_text())
    card["name"] = "s2lift"
    (a.out / "model_card.json").write_text(json.dumps(card, indent=2))
    models = [RowModel(a.shipped), RowModel(int8)]  # the runtime's session: 2 threads, no spinning
    sessions, sides = [m.session for m in models], [m.input_size for m in models]
    tiles = list(np.random.default_rng(0).integers(0, 256, (2, 512, 512, 3), np.uint8))
    pre, run = [[], []], [[], []]
    for r in range(a.rounds + 2):
        for k in ((0, 1) if r % 2 == 0 else (1, 0)):
            t0 = time.perf_counter()
            inp = preprocess_into(tiles, sides[k], None)
            t1 = time.perf_counter()
            sessions[k].run(None, {"image": inp})
            t2 = time.perf_counter()
            if r >= 2:
                pre[k].append((t1 - t0) * 1e3)
                run[k].append((t2 - t1) * 1e3)
    for k, name in enumerate((a.shipped, int8)):
        print(f"{name}: input {sides[k]} px, preprocess {np.median(pre[k]):.2f} ms, session {np.median(run[k]):.2f} ms "
              f"(median of {a.rounds}, 2 tiles, 2 threads)")
    both = [np.median(np.add(pre[k], run[k])) for k in range(2)]
    print(f"lifted / shipped: session {np.median(run[1]) / np.median(run[0]):.3f}x, "
          f"preprocess + session {both[1] / both[0]:.3f}x (issue 15 item 4: <= 1.1x)")
    return 0


if __name__ == "__main__":
    sys.exit(main())
