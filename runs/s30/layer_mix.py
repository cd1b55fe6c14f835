"""Issue 15, round 24c: where do the two fine-tune directions live? A layer-wise mix of two averages of one lineage:
the encoder (fold stem, down path, context layers) from checkpoint ENC and the decoder and head from DEC, BN
statistics with their layers; the threshold chosen on val as edge-soup chooses it. Then score with score.sh.

    python runs/s30/layer_mix.py ENC.pt DEC.pt OUT.pt   (repo root, venv active, ../shared/crdld present)
"""
from __future__ import annotations

import sys
from pathlib import Path

import torch

from export.data import load_split
from export.model import UNet, UNetSpec
from export.train import evaluate

ENCODER = ("fold.", "down.", "context.")


def main() -> None:
    enc_p, dec_p, out = (Path(a) for a in sys.argv[1:4])
    enc = torch.load(enc_p, map_location="cpu", weights_only=False)
    dec = torch.load(dec_p, map_location="cpu", weights_only=False)
    if enc["spec"] != dec["spec"] or enc["model"].keys() != dec["model"].keys():
        raise SystemExit("layer_mix: the checkpoints are not one architecture")
    state = {k: (enc if k.startswith(ENCODER) else dec)["model"][k].clone() for k in dec["model"]}
    spec = UNetSpec(**dec["spec"])
    net = UNet(spec).to(memory_format=torch.channels_last)
    net.load_state_dict(state)
    va_imgs, va_labs = load_split(Path("../shared/crdld/val"))
    metrics = evaluate(net, va_imgs, va_labs, spec.input_size, dec.get("loss", "bce_dice"), 3.0)
    out.parent.mkdir(parents=True, exist_ok=True)
    torch.save({**dec, "model": net.state_dict(), "metrics": metrics, "best": metrics["val_iou"],
                "threshold": metrics["val_threshold"],
                "soup": {"encoder": str(enc_p), "decoder": str(dec_p), "layer_mix": True}}, out)
    n_enc = sum(v.numel() for k, v in state.items() if k.startswith(ENCODER))
    print(f"layer_mix: {out}: encoder ({n_enc} values) from {enc_p}, the rest from {dec_p}; "
          f"val IoU {metrics['val_iou']:.4f} at {metrics['val_threshold']}")


if __name__ == "__main__":
    main()
