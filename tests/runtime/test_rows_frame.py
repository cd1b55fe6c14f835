"""edge.rows.frame: rows found on a working mask still meet the frame's borders once scaled to it."""

from __future__ import annotations

import math

import cv2
import numpy as np
import pytest

from edge.rows import Row, extract_rows
from edge.rows.frame import to_frame


def _oblique_mask(h: int, w: int) -> np.ndarray:
    m = np.zeros((h, w), np.uint8)
    for xb, xt in ((0.2, 0.35), (0.5, 0.5), (0.8, 0.65)):
        cv2.line(m, (round(xb * w), h - 1), (round(xt * w), 0), 255, 5)
    return m


@pytest.mark.parametrize(("mask_h", "frame_h"), [(256, 512), (192, 512), (160, 720), (256, 720)])
def test_border_rows_reach_the_frame_borders(mask_h, frame_h):
    mask_w, frame_w = round(mask_h * 16 / 9), round(frame_h * 16 / 9)
    rows = extract_rows(_oblique_mask(mask_h, mask_w))
    assert len(rows) == 3
    for r in rows:
        f = to_frame(r, (mask_h, mask_w), (frame_w, frame_h))
        s = r.scaled(frame_w / mask_w, frame_h / mask_h)
        # Row.scaled alone stops (s - 1) / 2 px short of the last pixel row; to_frame ends on it
        assert float(s.points[0, 1]) < frame_h - 1.0 - 0.2
        assert float(f.points[0, 1]) == pytest.approx(frame_h - 1.0, abs=1e-3)
        assert float(f.points[-1, 1]) == pytest.approx(0.0, abs=1e-3)
        # moved along the row: the same line, the same angle, x_bottom where it meets y = H - 1
        assert f.angle_deg == s.angle_deg
        assert f.x_bottom == pytest.approx(float(f.x_at(frame_h - 1.0)), abs=1e-2)
        assert float(np.abs(f.x_at(np.array([0.3, 0.6]) * frame_h) - s.x_at(np.array([0.3, 0.6]) * frame_h)).max()) < 1e-2
        assert np.all(np.isfinite(f.points))
        assert (f.confidence, f.curved, f.support_px) == (s.confidence, s.curved, s.support_px)


def test_interior_ends_are_only_scaled():
    r = Row(points=np.array([[50.0, 150.0], [60.0, 40.0]], np.float32), angle_deg=math.degrees(math.atan(10 / 110)),
            x_bottom=59.0, confidence=0.8, curved=False, support_px=100.0)
    f, s = to_frame(r, (192, 341), (910, 512)), r.scaled(910 / 341, 512 / 192)
    assert np.array_equal(f.points, s.points) and f.x_bottom == s.x_bottom


def test_a_row_leaving_through_the_side_ends_on_the_side_border():
    # near end on the bottom border, far end on the left border of a 100 x 200 mask
    r = Row(points=np.array([[60.0, 99.0], [0.0, 30.0]], np.float32), angle_deg=math.degrees(math.atan(60 / 69)),
            x_bottom=60.0, confidence=1.0, curved=False, support_px=80.0)
    f = to_frame(r, (100, 200), (700, 350))
    assert float(f.points[-1, 0]) == pytest.approx(0.0, abs=1e-3)
    assert float(f.points[0, 1]) == pytest.approx(349.0, abs=1e-3)
    assert f.x_bottom == pytest.approx(float(f.x_at(349.0)), abs=1e-2)


@pytest.mark.parametrize("vanishing_point", [True, False])
@pytest.mark.parametrize("mask_h", [512, 720])
def test_rows_of_a_mask_taller_than_the_working_grid_meet_its_borders(mask_h, vanishing_point):
    """extract_rows on a mask larger than rows.work_height (the classical baseline's 512 px masks, any
    caller's own): the rows are found on the 256 px working grid, yet still run from the mask's last
    pixel row to its first, and x_bottom lies on the row's line there (the fan path used to leave it
    at the working grid's bottom row, half a working pixel up)."""
    from edge.config import RowsConfig

    w = round(mask_h * 16 / 9)
    m = _oblique_mask(mask_h, w)
    rows = extract_rows(m, RowsConfig(vanishing_point=vanishing_point))
    assert len(rows) == 3
    truth = [(round(xb * w), round(xt * w)) for xb, xt in ((0.2, 0.35), (0.5, 0.5), (0.8, 0.65))]
    for r, (xb, xt) in zip(rows, truth, strict=True):
        ys = r.points[:, 1]
        assert float(ys.max()) == mask_h - 1.0 and float(ys.min()) == 0.0
        assert r.x_bottom == pytest.approx(float(r.x_at(mask_h - 1.0)), abs=1e-3)
        assert abs(r.x_bottom - xb) < 0.5 * mask_h / 256  # within half a working pixel of the drawn line
        assert abs(float(r.x_at(0.0)) - xt) < 0.5 * mask_h / 256
