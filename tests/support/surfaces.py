"""Two 128 x 128 BGR frames for the re-toning tests (lab.surface, export.retone)."""

from __future__ import annotations

import numpy as np


def stylised_render(shadow: bool = False) -> np.ndarray:
    """A render's look: reddish soil with clods, three saturated green rows (x = 24, 64, 104), optionally a hard
    cast shadow over x < 40."""
    rng = np.random.default_rng(0)
    img = np.clip(np.array((50, 70, 130), np.float32) + rng.normal(0, 12, (128, 128, 1)), 0, 255)
    for x in (24, 64, 104):
        img[:, x - 4:x + 4] = (30, 190, 50)
    if shadow:
        img[:, :40] *= 0.35
    return img.astype(np.uint8)


def real_frame() -> np.ndarray:
    """A real field's look: grey stony soil and yellow-green plants in two rows (x = 44, 86), away from the render's."""
    rng = np.random.default_rng(1)
    img = np.clip(np.array((105, 112, 118), np.float32) + rng.normal(0, 20, (128, 128, 1)), 0, 255)
    for x in (44, 86):
        img[10:120, x - 3:x + 3] = (40, 165, 140)
    return img.astype(np.uint8)
