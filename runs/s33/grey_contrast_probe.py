"""Round 29f (issue 15): would a contrast stretch of mono frames at run time help the shipped model on greyscale?

    python runs/s33/grey_contrast_probe.py ../shared/crdld/val /work/tmp/grey-probe 80
    for n in grey clahe stretch; do edge-eval /work/tmp/grey-probe/$n --mode tiles --no-baseline \
      --out /work/tmp/grey-probe/eval-$n --no-progress | grep unet-tiles; done

Writes the first N val images (natural order) three ways, each with its label, outside the repository: grey (the
suite's greyscale, ``export.conditions.greyscale``), clahe (grey, then OpenCV CLAHE, clip 2, 8 x 8 tiles) and
stretch (grey, then the 1-99 % percentiles stretched to 0-255); JPEG quality 98.
"""

from __future__ import annotations

import shutil
import sys
from pathlib import Path

import cv2
import numpy as np

from edge.source import natural_key
from export.conditions import greyscale

_CLAHE = cv2.createCLAHE(clipLimit=2.0, tileGridSize=(8, 8))


def _stretch(grey: np.ndarray) -> np.ndarray:
    lo, hi = np.percentile(grey, [1, 99])
    return np.clip((grey.astype(np.float32) - lo) / max(hi - lo, 1e-6) * 255, 0, 255).astype(np.uint8)


VIEWS = {
    "grey": greyscale,
    "clahe": lambda im: cv2.cvtColor(_CLAHE.apply(cv2.cvtColor(im, cv2.COLOR_BGR2GRAY)), cv2.COLOR_GRAY2BGR),
    "stretch": lambda im: cv2.cvtColor(_stretch(cv2.cvtColor(im, cv2.COLOR_BGR2GRAY)), cv2.COLOR_GRAY2BGR),
}


def main(src: Path, out: Path, n: int) -> int:
    imgs = sorted((src / "image").iterdir(), key=lambda p: natural_key(p.name))[:n]
    for name, view in VIEWS.items():
        d = out / name
        shutil.rmtree(d, ignore_errors=True)
        (d / "image").mkdir(parents=True)
        (d / "label").mkdir()
        for p in imgs:
            cv2.imwrite(str(d / "image" / p.name), view(cv2.imread(str(p))), [cv2.IMWRITE_JPEG_QUALITY, 98])
            shutil.copy(src / "label" / p.name, d / "label" / p.name)
    print(f"grey_contrast_probe: {len(imgs)} images x {len(VIEWS)} views in {out}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main(Path(sys.argv[1]), Path(sys.argv[2]), int(sys.argv[3])))
