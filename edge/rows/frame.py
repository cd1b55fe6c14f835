"""Rows from the working mask to the frame: scaled, and still meeting the frame's borders."""

from __future__ import annotations

import numpy as np

from edge.rows.row import Row


def to_frame(row: Row, mask_hw: tuple[int, int], frame_wh: tuple[int, int]) -> Row:
    """A row found in a (h, w) working mask, in the pixels of a ``frame_wh`` = (width, height) frame.

    ``Row.scaled`` maps pixel centres (x' = (x + 0.5) s - 0.5), so a row ending on the mask's last
    pixel row, y = h - 1, ends at (h - 0.5) s - 0.5 in the frame: short of the frame's last pixel row
    by (s - 1) / 2 px (0.5 px from a 256 px working height to 512 px, 0.8 px from 192, 0.9 px from 256 to
    720). An end on a border of the mask (y = 0 or h - 1, x = 0 or w - 1) is therefore moved along the
    row's end segment onto that border of the frame, and ``x_bottom`` (where the row meets y = H - 1)
    is moved along the near segment by the same rule; every other point is ``Row.scaled``'s.

    Parameters
    ----------
    row : Row
        In working-mask px (x right, y down, pixel centres at integers).
    mask_hw : (int, int)
        The working mask's (height, width), px.
    frame_wh : (int, int)
        The frame's (width, height), px.
    """
    mh, mw = int(mask_hw[0]), int(mask_hw[1])
    fw, fh = int(frame_wh[0]), int(frame_wh[1])
    s = row.scaled(fw / mw, fh / mh)
    src = row.points
    pts = s.points.astype(np.float64)
    if pts.shape[0] < 2:
        return s
    moved = False
    for end, nb in ((0, 1), (-1, -2)):
        for axis, m_last, f_last in ((1, mh - 1.0, fh - 1.0), (0, mw - 1.0, fw - 1.0)):
            v = float(src[end, axis])
            target = f_last if v >= m_last else (0.0 if v <= 0.0 else None)
            if target is None:
                continue
            d = pts[end] - pts[nb]
            if abs(d[axis]) < 1e-9:
                continue
            pts[end] = pts[end] + (target - pts[end, axis]) / d[axis] * d
            moved = True
    if not moved:
        return s
    x_bottom = s.x_bottom
    yb = (mh - 0.5) * (fh / mh) - 0.5  # where Row.scaled put the mask's bottom pixel row
    near = s.points.astype(np.float64)
    dy = near[0, 1] - near[1, 1]
    if abs(dy) > 1e-9:
        x_bottom = s.x_bottom + (fh - 1.0 - yb) * (near[0, 0] - near[1, 0]) / dy
    pts[:, 0] = np.clip(pts[:, 0], 0.0, fw - 1.0)
    pts[:, 1] = np.clip(pts[:, 1], 0.0, fh - 1.0)
    return Row(points=pts.astype(np.float32), angle_deg=s.angle_deg, x_bottom=float(x_bottom),
               confidence=s.confidence, curved=s.curved, support_px=s.support_px)
