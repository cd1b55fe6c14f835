"""edge.row_ends.field_end with a non-finite end distance: nothing seen that frame, never an exception
(edge-sim headland R=30 seed 4 raised IndexError in field_end before the guard)."""

from __future__ import annotations

import math

import numpy as np
import pytest

from edge.camera import d435i_intrinsics
from edge.config import CameraMount
from edge.row_ends import RowEnd, field_end
from edge.rows import Row

W, H = 1280, 720
INTR = d435i_intrinsics(W, H)
MOUNT = CameraMount(height_m=1.0, pitch_deg=35.0)


def row(x: float) -> Row:
    pts = np.array([[x, H - 1.0], [x, H / 2]], np.float32)
    return Row(points=pts, angle_deg=0.0, x_bottom=x, confidence=0.9, curved=False)


def end(d: float) -> RowEnd:
    return RowEnd(near_m=1.0, far_m=d, end=True, end_y_px=400.0, end_x_px=640.0, distance_m=d, confidence=0.8)


@pytest.mark.parametrize("bad", [math.nan, math.inf])
def test_a_non_finite_end_is_not_seen(bad):
    rows = [row(400.0), row(640.0), row(880.0)]
    # the tracked row's own end non-finite
    f = field_end(rows, [end(4.0), end(bad), end(4.1)], rows[1], INTR, MOUNT)
    assert not f.seen
    # an inferred tracked row (not among the rows): a non-finite neighbour is left out of the median
    f = field_end(rows, [end(bad), end(4.0), end(4.1)], row(1100.0), INTR, MOUNT)
    assert f.seen and f.distance_m == pytest.approx(4.0, abs=0.11)
    f = field_end(rows, [end(bad), end(bad), None], row(1100.0), INTR, MOUNT)
    assert not f.seen


def test_finite_ends_unchanged():
    rows = [row(400.0), row(640.0), row(880.0)]
    f = field_end(rows, [end(4.0), end(4.05), end(4.1)], rows[1], INTR, MOUNT)
    assert f.seen and f.distance_m == pytest.approx(4.05)
