"""Round 29 (issue 15): CRDLD train labels with their straight rows redrawn through one vanishing point.

    python runs/s33/refit_labels.py ../shared/crdld /work/data/crdld-refit

On flat ground parallel straight rows meet at one point in the image; the hand-drawn CRDLD lines do not
quite (docs/experiments.md, "How much of the mount conditions' loss is the labels'"). This writes a
CRDLD-style root OUT (outside the repository) whose train/label holds each train label with its rows
redrawn by ``lab.metrics.rows_through_one_point`` (each row keeps its slope and its own vertical extent,
drawn 7 px wide at 512 px like CRDLD's) where that is defined (3 or more rows, none curved) and moves no
row more than MAX_SHIFT_PX at y = 400 px; other labels are copied as they are. train/image and val are
symbolic links to the source (val keeps the hand labels, so edge-train's epoch choice and every score are
against the original labels). Prints how many labels were redrawn and the rows' median shift at y = 400.
"""

from __future__ import annotations

import shutil
import sys
from pathlib import Path

import cv2
import numpy as np

from export.conditions import draw_label
from export.data import list_pairs, read_label
from lab.labels import label_rows
from lab.metrics import rows_through_one_point

SIZE = 512
MAX_SHIFT_PX = 12.0  # a redraw that moves any row farther than this at y = 400 px is a bad fit (a few nearly
                     # parallel rows, a bent hand-drawn line): that label is kept as drawn


def refit(lab: np.ndarray) -> tuple[np.ndarray | None, list[float]]:
    """(redrawn 0/255 label or None, each row's |shift| at y = 400 px) of one (512, 512) {0, 1} label."""
    rows = label_rows(lab)
    met = rows_through_one_point(rows, SIZE, SIZE)
    if met is None or len(met) != len(rows):
        return None, []
    lines, shifts = [], []
    for old, new in zip(rows, met):
        lo, hi = float(old.points[:, 1].min()), float(old.points[:, 1].max())
        keep = (new.points[:, 1] >= lo) & (new.points[:, 1] <= hi)
        if keep.sum() < 2:
            return None, []
        lines.append(new.points[keep])
        shifts.append(abs(float(new.x_at(400.0)) - float(old.x_at(400.0))))
    if max(shifts) > MAX_SHIFT_PX:
        return None, []
    return draw_label(lines, (SIZE, SIZE)), shifts


def main(src: Path, out: Path) -> int:
    (out / "train" / "label").mkdir(parents=True, exist_ok=True)
    for link, target in ((out / "train" / "image", src / "train" / "image"), (out / "val", src / "val")):
        if not link.exists():
            link.symlink_to(target.resolve())
    redrawn, shifts = 0, []
    pairs = list_pairs(src / "train")
    for img, lp in pairs:
        new, sh = refit(read_label(lp, (SIZE, SIZE)))
        dst = out / "train" / "label" / f"{img.stem}.png"
        if new is None:
            shutil.copyfile(lp, dst.with_suffix(lp.suffix))
        else:
            cv2.imwrite(str(dst), new)
            redrawn += 1
            shifts += sh
    print(f"refit_labels: {redrawn} of {len(pairs)} train labels redrawn through one point; median row shift at "
          f"y = 400 px {np.median(shifts):.1f} px (p90 {np.percentile(shifts, 90):.1f} px)")
    return 0


if __name__ == "__main__":
    raise SystemExit(main(Path(sys.argv[1]), Path(sys.argv[2])))
