"""Image rows of straight ground lines, for steering tests (a D435i 1280x720 on a 1.0 m / 35 deg mount)."""

from __future__ import annotations

import math

import numpy as np

from edge.camera import d435i_intrinsics, ground_to_pixel
from edge.config import CameraMount
from edge.rows import Row

W, H = 1280, 720
INTR = d435i_intrinsics(W, H)
MOUNT = CameraMount(height_m=1.0, pitch_deg=35.0)


def ground_row(y0: float, heading_rad: float) -> Row:
    """The image Row of the straight ground line through (0, y0) m with direction ``heading_rad`` (CCW +),
    seen 1.6-8 m ahead, in (W, H) px with INTR and MOUNT."""
    xs = np.linspace(1.6, 8.0, 60)
    g = np.stack([xs, y0 + xs * math.tan(heading_rad)], axis=1)
    px = ground_to_pixel(g, INTR, MOUNT)
    px = px[(px[:, 0] >= 0) & (px[:, 0] <= W - 1) & (px[:, 1] >= 0) & (px[:, 1] <= H - 1)]
    px = px[np.argsort(-px[:, 1])]
    near, far = px[0], px[-1]
    angle = math.degrees(math.atan2(far[0] - near[0], near[1] - far[1]))
    x_bottom = near[0] + (H - 1 - near[1]) * (far[0] - near[0]) / (far[1] - near[1])
    return Row(points=px.astype(np.float32), angle_deg=angle, x_bottom=float(x_bottom), confidence=0.9, curved=False)
