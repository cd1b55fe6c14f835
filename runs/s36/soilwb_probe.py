"""Round 36 probe: a white balance measured on the soil only, the shipped model and pipeline otherwise unchanged.

    python runs/s36/soilwb_probe.py OUT [CONDITIONS]      (repository root, venv active)

edge-suite on ../shared/crdld/val (the 20-frame rendered sets from /work/data/suite-render) with every image,
after its condition, given per-channel gains before the model and the baseline see it. The gains move the mean
colour of the image's soil (pixels under the Otsu threshold of excess green, 2g - r - b on chromaticities, and
neither dark nor clipped: luma above 0.3 x the frame's median and 8, below 250) onto the mean soil colour of CRDLD train (measured the same way on every
5th train image), with the luma of the soil kept; gains held to GAIN_LO-GAIN_HI (env, default 0.7-1.43).
Unlike grey world (runs/s35/greyworld_probe.py) the leaves never enter the estimate, and a frame is left as it is
when under MIN_SOIL (env, default 0.25) of its pixels are soil (a closed canopy) or when it has no colour (a mono
or NIR camera: mean chroma spread under 0.01). With GATE (env, e.g. 1.2) a frame is corrected only when some gain is
at least GATE or at most 1 / GATE (a colour cast, not a field's own soil colour). SUITE_ARGS adds edge-suite
options (e.g. '--model M.onnx').
"""
import os
import sys
from pathlib import Path

import cv2
import numpy as np
from probe_suite import run

LO = float(os.environ.get("GAIN_LO", 0.7))
HI = float(os.environ.get("GAIN_HI", 1.43))
MIN_SOIL = float(os.environ.get("MIN_SOIL", 0.25))
GATE = float(os.environ.get("GATE", 1.0))


def soil_pixels(bgr: np.ndarray) -> tuple[np.ndarray | None, float]:
    """BGR float32 rows of the frame's soil pixels (None for a frame without colour) and the soil share."""
    f = bgr.reshape(-1, 3).astype(np.float32)
    s = f.sum(1) + 1e-3
    ch = f / s[:, None]
    if float(np.abs(ch - 1 / 3).mean()) < 0.01:
        return None, 0.0
    exg = 2 * ch[:, 1] - ch[:, 0] - ch[:, 2]
    u8 = np.clip((exg + 1) * 127.5, 0, 255).astype(np.uint8)
    t, _ = cv2.threshold(u8.reshape(-1, 1), 0, 255, cv2.THRESH_BINARY + cv2.THRESH_OTSU)
    luma = f @ np.array([0.114, 0.587, 0.299], np.float32)
    soil = (u8 <= t) & (luma > max(8.0, 0.3 * float(np.median(luma)))) & (luma < 250)
    return f[soil], float(soil.mean())


def reference() -> np.ndarray:
    from export.data import list_pairs
    ms = []
    for p, _ in list_pairs(Path("../shared/crdld/train"))[::5]:
        px, _ = soil_pixels(cv2.resize(cv2.imread(str(p)), (512, 512), interpolation=cv2.INTER_AREA))
        if px is not None and len(px):
            ms.append(px.mean(0))
    return np.mean(ms, axis=0)


REF = reference()
print("CRDLD train soil mean BGR", np.round(REF, 1), file=sys.stderr)


def balance(bgr: np.ndarray) -> np.ndarray:
    """The frame with its soil's mean colour moved onto REF (or as it is: see the module docstring)."""
    px, share = soil_pixels(bgr)
    if px is None or share < MIN_SOIL:
        return bgr
    m = px.mean(0) + 1e-3
    g = np.clip(REF * (m.sum() / REF.sum()) / m, LO, HI)
    if float(np.abs(np.log(g)).max()) < np.log(GATE):
        return bgr
    return np.clip(bgr.astype(np.float32) * g, 0, 255).astype(np.uint8)


sys.exit(run(balance, sys.argv[1], sys.argv[2] if len(sys.argv) > 2 else None, os.environ.get("SUITE_ARGS", "").split()))
