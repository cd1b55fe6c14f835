"""Issue 19 / reproducibility: the shipped FP32 model quantised as edge-export does (QDQ, per channel, QUInt8
activations, QInt8 weights, the same 200 calibration views), once as shipped and once with ``reduce_range``
(7-bit weights: no int16 saturation in the u8 x s8 kernels of x86 CPUs without VNNI), to test whether this
AVX2-only CPU's INT8 val CRDA (0.745, against 0.747 where the model was measured) comes from that saturation.

    python runs/s18/reduce_range.py OUT_DIR      (then edge-eval ... --model OUT_DIR/{same,reduced}.onnx)
"""

from __future__ import annotations

import sys
import tempfile
from pathlib import Path

from export.onnx_export import calibration_views
from edge.inference import preprocess


def main() -> None:
    from onnxruntime.quantization import CalibrationDataReader, QuantFormat, QuantType, quantize_static
    from onnxruntime.quantization.shape_inference import quant_pre_process

    out = Path(sys.argv[1])
    out.mkdir(parents=True, exist_ok=True)
    calib = calibration_views(Path("../shared/crdld/unlabelled/image"), 256, 200)

    class Reader(CalibrationDataReader):
        def __init__(self) -> None:
            self.it = iter(calib)

        def get_next(self):
            im = next(self.it, None)
            return None if im is None else {"image": preprocess([im], 256)}

    with tempfile.TemporaryDirectory() as td:
        pre = Path(td) / "pre.onnx"
        quant_pre_process("edge/models/croprow_unet_fp32.onnx", str(pre), skip_symbolic_shape=True)
        for name, rr in (("same", False), ("reduced", True)):
            quantize_static(str(pre), str(out / f"{name}.onnx"), Reader(), quant_format=QuantFormat.QDQ,
                            per_channel=True, reduce_range=rr, activation_type=QuantType.QUInt8,
                            weight_type=QuantType.QInt8)
            print(f"wrote {out / name}.onnx (reduce_range={rr})")


if __name__ == "__main__":
    main()
