"""Issue 19 / reproducibility: the shipped FP32 model quantised as edge-export does
(``export.onnx_export.quantize_int8``: QDQ, per channel, QUInt8 activations, QInt8 weights, the same 200
calibration views), once as shipped and once with ``reduce_range`` (7-bit weights: no int16 saturation in the
u8 x s8 kernels of x86 CPUs without VNNI), to test whether this AVX2-only CPU's INT8 val CRDA (0.745, against
0.747 where the model was measured) comes from that saturation.

    python runs/s18/reduce_range.py OUT_DIR      (then edge-eval ... --model OUT_DIR/{same,reduced}.onnx)
"""

from __future__ import annotations

import sys
from pathlib import Path

from export.onnx_export import calibration_views, quantize_int8


def main() -> None:
    out = Path(sys.argv[1])
    out.mkdir(parents=True, exist_ok=True)
    calib = calibration_views(Path("../shared/crdld/unlabelled/image"), 256, 200)
    for name, rr in (("same", False), ("reduced", True)):
        quantize_int8(Path("edge/models/croprow_unet_fp32.onnx"), out / f"{name}.onnx", calib, 256, reduce_range=rr)
        print(f"wrote {out / name}.onnx (reduce_range={rr})")


if __name__ == "__main__":
    main()
