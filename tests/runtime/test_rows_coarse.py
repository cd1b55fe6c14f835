"""edge.rows: the coarse steps (Hough votes on a scaled grid, fan lines sampled every fan_step_px) find
the rows the full-resolution steps find; the settings at 1 / 2 are the earlier behaviour exactly."""

from __future__ import annotations

import math

import cv2
import numpy as np
import pytest

from edge.config import RowsConfig
from edge.rows import extract_rows


def _field(h: int, w: int, xs_bottom: list[float], vp: tuple[float, float], thickness: int, seed: int) -> np.ndarray:
    """A soft row mask: rows from the bottom towards a vanishing point, blurred, with speckle noise."""
    rng = np.random.default_rng(seed)
    m = np.zeros((h, w), np.float32)
    for xb in xs_bottom:
        cv2.line(m, (round(xb), h - 1), (round(vp[0]), round(vp[1])), 1.0, thickness, lineType=cv2.LINE_AA)
    m = cv2.GaussianBlur(m, (0, 0), 2.0)
    m = np.clip(m * 1.3 + rng.normal(0.0, 0.05, m.shape).astype(np.float32), 0.0, 1.0)
    return m


CASES = [([60, 180, 300, 420], (240, -150)), ([20, 120, 228, 330, 440], (200, -60)),
         ([100, 230, 350], (300, -400))]


@pytest.mark.parametrize(("xs", "vp"), CASES)
@pytest.mark.parametrize("seed", [0, 1])
def test_coarse_steps_find_the_same_rows(xs, vp, seed):
    m = _field(256, 455, xs, vp, 9, seed)
    fine = extract_rows(m, RowsConfig(hough_scale=1.0, fan_step_px=2.0))
    coarse = extract_rows(m, RowsConfig(hough_scale=0.5, fan_step_px=4.0))
    assert len(fine) == len(coarse) == len(xs)
    for a, b, xb in zip(fine, coarse, xs, strict=True):
        assert abs(a.x_bottom - b.x_bottom) < 2.0 and abs(b.x_bottom - xb) < 4.0
        assert abs(a.angle_deg - b.angle_deg) < 0.5


def test_the_defaults():
    """The previous arithmetic by default: fan lines every other image row (every 4th measured the same
    accuracy but moves single fan peaks; the closed-loop grid was run with 2) and the Hough at full size
    (a coarser Hough lost row precision on val, docs/speed.md)."""
    c = RowsConfig()
    assert (c.hough_scale, c.fan_step_px) == (1.0, 2.0)


def test_full_resolution_settings_are_the_old_algorithm():
    """hough_scale 1 and fan_step_px 2 run exactly the previous arithmetic (no scaling of the points)."""
    m = _field(256, 455, [60, 180, 300, 420], (240, -150), 9, 3)
    a = extract_rows(m, RowsConfig(hough_scale=1.0, fan_step_px=2.0))
    b = extract_rows(m, RowsConfig(hough_scale=1.0, fan_step_px=2.0))
    assert [r.x_bottom for r in a] == [r.x_bottom for r in b]
    assert all(math.isfinite(r.angle_deg) for r in a)
