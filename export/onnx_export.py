"""edge-export: trained checkpoint -> fp32 ONNX -> INT8 ONNX, with checks and a parity report.

    edge-export runs/edge16/best.pt --out edge/models --calib ../shared/crdld/unlabelled/image \
        --val ../shared/crdld/val

1. fp32: ``torch.onnx.export`` (dynamo exporter) of ``ProbabilityHead(UNet)`` (opset 18, dynamic
   batch, one file, batch-norm folded),
   checked against torch on real images (max |diff| of probabilities).
2. INT8: onnxruntime ``quant_pre_process`` then ``quantize_static`` (QDQ, per-channel,
   QUInt8 activations, QInt8 weights), calibrated on ``--calib`` images seen the way the
   runtime sees them (whole frames and 16:9-tile-like crops, resized to the input).
3. Parity on ``--val``: IoU between the fp32 and INT8 hard masks, and per-tile latency of both
   in one run. Writes ``model_card.json`` (merged with an existing one) beside the models.
"""

from __future__ import annotations

import argparse
import json
import sys
import tempfile
import time
import warnings
from pathlib import Path

import cv2
import numpy as np

from edge.inference import RowModel, file_sha256, preprocess
from edge.source import IMAGE_EXTENSIONS, natural_key
from export.data import list_pairs

OPSET = 18
FP32_NAME = "croprow_unet_fp32.onnx"
INT8_NAME = "croprow_unet_int8.onnx"


def export_fp32(ckpt_path: Path, out_path: Path) -> dict:
    """Checkpoint -> single-file fp32 ONNX with a dynamic batch axis. Returns checkpoint metadata."""
    from export.model import ProbabilityHead, UNetSpec, load_net

    net, ck = load_net(ckpt_path)
    spec = UNetSpec(**ck["spec"])
    model = ProbabilityHead(net).eval()
    export_module(model, spec.input_size, out_path)
    return {"spec": ck["spec"], "epoch": ck["epoch"] + 1, "threshold": ck.get("threshold", 0.5),
            "train_metrics": ck.get("metrics", {}), "loss": ck.get("loss"), "seed": ck.get("seed"), "model": model}


def export_module(model, input_size: int, out_path: Path) -> None:
    """A torch module taking (N, 3, S, S) images (S = ``input_size``) -> single-file fp32 ONNX, input
    ``image``, output ``row_prob``, dynamic batch, opset ``OPSET``: what every exported model is."""
    import torch

    x = torch.zeros(2, 3, input_size, input_size)
    out_path.parent.mkdir(parents=True, exist_ok=True)
    with warnings.catch_warnings():
        # torch 2.13's own exporter copies its pytree specs through a deprecated LeafSpec check: not ours to act on
        warnings.filterwarnings("ignore", message=r"`isinstance\(treespec, LeafSpec\)` is deprecated",
                                category=FutureWarning)
        torch.onnx.export(model, (x,), str(out_path), input_names=["image"], output_names=["row_prob"],
                          opset_version=OPSET, dynamo=True, external_data=False, verbose=False,
                          dynamic_shapes={"x": {0: torch.export.Dim("batch", min=1, max=64)}})


def check_against_torch(model, onnx_path: Path, images: list[np.ndarray]) -> float:
    """Max |p_torch - p_onnx| over ``images`` (BGR uint8)."""
    import torch

    rm = RowModel(onnx_path)
    with torch.no_grad():
        pt = model(torch.from_numpy(preprocess(images, rm.input_size))).numpy()[:, 0]
    return float(np.abs(pt - rm.predict(images)).max())


def calibration_views(folder: Path, size: int, n: int, seed: int = 0) -> list[np.ndarray]:
    """Calibration inputs as the runtime sees them: whole frames and tile-like (w/h ~ 0.56) crops."""
    files = sorted((p for p in folder.iterdir() if p.suffix.lower() in IMAGE_EXTENSIONS), key=lambda p: natural_key(p.name))
    rng = np.random.default_rng(seed)
    pick = rng.choice(len(files), size=min(n, len(files)), replace=False)
    views = []
    for k, i in enumerate(pick):
        im = cv2.imread(str(files[i]), cv2.IMREAD_COLOR)
        if im is None:
            continue
        h, w = im.shape[:2]
        if k % 2:
            cw = int(w * 0.56)
            x0 = int(rng.integers(0, w - cw + 1))
            im = im[:, x0:x0 + cw]
        views.append(cv2.resize(im, (size, size), interpolation=cv2.INTER_AREA))
    return views


def quantize_int8(fp32_path: Path, int8_path: Path, calib: list[np.ndarray], size: int,
                  reduce_range: bool = False) -> None:
    """``fp32_path`` to a static INT8 QDQ model (per channel, QUInt8 activations, QInt8 weights) calibrated on
    ``calib`` (BGR views); ``reduce_range``: 7-bit weights (onnxruntime's option for x86 CPUs without VNNI)."""
    from onnxruntime.quantization import CalibrationDataReader, QuantFormat, QuantType, quantize_static
    from onnxruntime.quantization.shape_inference import quant_pre_process

    class Reader(CalibrationDataReader):
        def __init__(self) -> None:
            self.it = iter(calib)

        def get_next(self):
            im = next(self.it, None)
            return None if im is None else {"image": preprocess([im], size)}

    with tempfile.TemporaryDirectory() as td:
        pre = Path(td) / "pre.onnx"
        quant_pre_process(str(fp32_path), str(pre), skip_symbolic_shape=True)
        quantize_static(str(pre), str(int8_path), Reader(), quant_format=QuantFormat.QDQ, per_channel=True,
                        reduce_range=reduce_range, activation_type=QuantType.QUInt8, weight_type=QuantType.QInt8)


def parity(fp32_path: Path, int8_path: Path, val_dir: Path | None, threshold: float, limit: int | None,
           threads: int = 2) -> dict:
    """fp32 vs INT8: IoU of hard masks on val images and per-tile latency, measured in one run."""
    a, b = RowModel(fp32_path, threads=threads), RowModel(int8_path, threads=threads)
    out: dict = {}
    if val_dir is not None:
        pairs = list_pairs(val_dir)[:limit]
        inter = union = 0
        ious = []
        for ip, _ in pairs:
            im = cv2.imread(str(ip), cv2.IMREAD_COLOR)
            ma, mb = a.predict([im])[0] >= threshold, b.predict([im])[0] >= threshold
            i, u = int((ma & mb).sum()), int((ma | mb).sum())
            inter, union = inter + i, union + u
            ious.append(i / u if u else 1.0)
        out.update({"val_images": len(pairs), "mask_iou_pooled": inter / max(union, 1),
                    "mask_iou_mean": float(np.mean(ious)), "mask_iou_min": float(np.min(ious))})
    tiles = [np.random.default_rng(1).integers(0, 255, (512, 512, 3), dtype=np.uint8) for _ in range(2)]
    times = {"fp32": [], "int8": []}
    for m in (a, b):
        m.predict(tiles)
    for _ in range(15):  # interleaved so both see the same machine load
        for name, m in (("fp32", a), ("int8", b)):
            t0 = time.perf_counter()
            m.predict(tiles)
            times[name].append((time.perf_counter() - t0) * 1000 / len(tiles))
    fp, q = float(np.median(times["fp32"])), float(np.median(times["int8"]))
    out.update({"ms_per_tile_fp32": fp, "ms_per_tile_int8": q, "int8_speedup": fp / q, "threads": threads,
                "timing": "median of 15 interleaved runs, batch of 2 512x512 tiles resized to the input"})
    return out


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(prog="edge-export", description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("checkpoint", type=Path, help="best.pt / last.pt from edge-train")
    ap.add_argument("--out", type=Path, default=Path("edge/models"))
    ap.add_argument("--calib", type=Path, default=Path("../shared/crdld/unlabelled/image"))
    ap.add_argument("--calib-n", type=int, default=200)
    ap.add_argument("--val", type=Path, default=Path("../shared/crdld/val"), help="val split for the parity report")
    ap.add_argument("--val-limit", type=int, default=None)
    ap.add_argument("--name", default="croprow-unet-edge16")
    a = ap.parse_args(argv)
    if not a.checkpoint.is_file():
        print(f"edge-export: {a.checkpoint}: checkpoint not found", file=sys.stderr)
        return 2
    if not a.calib.is_dir():
        print(f"edge-export: {a.calib}: calibration folder not found", file=sys.stderr)
        return 2
    fp32, int8 = a.out / FP32_NAME, a.out / INT8_NAME
    from export.model import CheckpointError

    try:
        meta = export_fp32(a.checkpoint, fp32)
    except CheckpointError as e:
        print(f"edge-export: {e}", file=sys.stderr)
        return 2
    size = meta["spec"]["input_size"]
    calib = calibration_views(a.calib, size, a.calib_n)
    diff = check_against_torch(meta.pop("model"), fp32, calib[:8])
    print(f"fp32 ONNX {fp32}: max |torch - onnx| = {diff:.2e}", file=sys.stderr)
    if diff > 1e-3:
        print(f"edge-export: {fp32}: ONNX output differs from torch by {diff:.3g}", file=sys.stderr)
        return 1
    quantize_int8(fp32, int8, calib, size)
    rep = parity(fp32, int8, a.val if a.val.is_dir() else None, meta["threshold"], a.val_limit)
    print(json.dumps(rep, indent=2))
    card_path = a.out / "model_card.json"
    card = json.loads(card_path.read_text()) if card_path.is_file() else {}
    card.update({
        "name": a.name, "threshold": meta["threshold"], "input_size": size, "spec": meta["spec"],
        "epoch": meta["epoch"], "loss": meta["loss"], "seed": meta["seed"], "checkpoint": str(a.checkpoint),
        "train_log_metrics": meta["train_metrics"], "onnx_opset": OPSET, "torch_onnx_max_abs_diff": diff,
        "calibration": {"folder": str(a.calib), "images": len(calib)}, "parity": rep,
        "models": {FP32_NAME: {"sha256": file_sha256(fp32), "bytes": fp32.stat().st_size, "precision": "fp32"},
                   INT8_NAME: {"sha256": file_sha256(int8), "bytes": int8.stat().st_size, "precision": "int8"}},
    })
    card_path.write_text(json.dumps(card, indent=2) + "\n")
    print(f"wrote {fp32}, {int8}, {card_path}", file=sys.stderr)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
