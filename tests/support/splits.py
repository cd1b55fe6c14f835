"""A tiny labelled split on disk in the CRDLD layout, for training tests."""

from __future__ import annotations

from pathlib import Path

import cv2
import numpy as np


def make_split(root: Path, n: int, seed: int) -> None:
    """Green slanted row lines on brown soil, labels as CRDLD draws them (white lines, 256x256)."""
    rng = np.random.default_rng(seed)
    (root / "image").mkdir(parents=True)
    (root / "label").mkdir(parents=True)
    for i in range(n):
        img = np.clip(np.full((512, 512, 3), (40, 70, 110), np.float64) + rng.normal(0, 12, (512, 512, 3)), 0, 255).astype(np.uint8)
        lab = np.zeros((256, 256), np.uint8)
        for k in range(4):
            xb = 60 + k * 130 + rng.integers(-20, 20)
            xt = 256 + (xb - 256) * 0.4
            cv2.line(img, (int(xb), 511), (int(xt), 0), (40, 160, 60), 14)
            cv2.line(lab, (int(xb / 2), 255), (int(xt / 2), 0), 255, 3)
        cv2.imwrite(str(root / "image" / f"{i}.jpg"), img)
        cv2.imwrite(str(root / "label" / f"{i}.jpg"), lab)
