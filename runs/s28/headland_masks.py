"""Issue 15: what each model's mask does at the end of the curved headland the closed loop drives
(``edge-sim --headland --radius 30 --seed 1``: beet-young, rows ending 60 m after the start), camera on row 0
at 4, 2.5 and 1 m before the row end and 1 m past it. Writes runs/s28/headland-masks.jpg (the frame, then one
mask per model, 0..1 as black..white) and prints the share of mask >= 0.5 in the top and bottom halves.

    python runs/s28/headland_masks.py NAME=MODEL.onnx ...   (repo root, venv active)
"""

from __future__ import annotations

import sys

import cv2
import numpy as np

from edge.camera import d435i_intrinsics
from edge.config import load_config
from edge.pipeline import Pipeline
from lab.render import CRDLD_MOUNT, Field, FieldParams, FieldRenderer, _pose_on_field


def main(specs: list[str]) -> None:
    models = dict(a.split("=", 1) for a in specs)
    # edge-sim's field for --headland --radius 30 --seed 1: the drive starts at s = -30 m, the rows end 60 m on
    params = FieldParams(radius_m=30.0, gap_length_m=(0.5, 1.5), row_end_s=30.0)
    ren = FieldRenderer(Field(params, seed=1), d435i_intrinsics(1280, 720), CRDLD_MOUNT)
    pipes = {k: Pipeline(load_config(None, overrides={"model": {"path": v}})) for k, v in models.items()}
    rows = []
    for ahead in (4.0, 2.5, 1.0, -1.0):
        img = ren.render(_pose_on_field(params, 30.0 - ahead, 0.0, 0.0), frame=0).bgr
        tiles = [cv2.resize(img, (320, 180))]
        for k, p in pipes.items():
            m = p.mask(img)
            col = cv2.cvtColor(cv2.resize((np.clip(m, 0, 1) * 255).astype(np.uint8), (320, 180)), cv2.COLOR_GRAY2BGR)
            cv2.putText(col, f"{k} end {ahead:+.1f} m", (5, 15), cv2.FONT_HERSHEY_SIMPLEX, 0.45, (0, 0, 255), 1)
            tiles.append(col)
            half = m.shape[0] // 2
            print(f"end {ahead:+.1f} m ahead  {k}: mask >= 0.5 in the top half {(m[:half] >= 0.5).mean():.4f}, "
                  f"bottom half {(m[half:] >= 0.5).mean():.4f}")
        rows.append(np.hstack(tiles))
    cv2.imwrite("runs/s28/headland-masks.jpg", np.vstack(rows), [cv2.IMWRITE_JPEG_QUALITY, 85])


if __name__ == "__main__":
    main(sys.argv[1:])
