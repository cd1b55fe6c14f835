"""Training labels whose straight rows meet at one point, as parallel crop rows on flat ground do.

    python -m export.refit --data ../shared/crdld --out /work/data/crdld-refit

Straight, parallel, evenly spaced rows on flat ground meet at one vanishing point in the image, and a
hand-drawn label's lines do not quite: at CRDA's scale (0.1 of the row spacing) the annotators' line errors
are as large as the model's (docs/experiments.md, "How much of the mount conditions' loss is the labels'").
This writes a copy of a CRDLD-style root whose ``train/label`` has each label's rows redrawn through their
least-squares common point (``lab.metrics.rows_through_one_point``: each row keeps its slope and the
extent the label fit gives it, ``lab.labels.label_rows``, which continues a row's line to the image border as
CRDA's ground truth does), drawn 7 px wide at 512 px as CRDLD's lines are. A label is kept as drawn where that is
undefined (fewer than 3 rows, a curved one) and where the redraw would move any row more than
``--max-shift-px`` at y = 400 of 512 px (nearly parallel rows, whose common point is ill-conditioned, or a
bent hand-drawn line): there the refit is not the better label. The two halves of that can be taken apart:
``--extent drawn`` keeps each row to the image rows the annotator drew it over (many hand-drawn rows stop short
of the bottom border), ``--lines own`` keeps each row's own line and only draws it out to the border.

``OUT/train/image`` and ``OUT/val`` are symbolic links to the source, so val keeps its hand-drawn labels
and every score (``edge-train``'s epoch choice, ``edge-eval``) is against them; train with
``edge-train --data OUT``. ``OUT/refit.jsonl`` says, per label, whether it was redrawn or why not.
Measured against the same recipe and seed on the hand-drawn labels (docs/experiments.md, round 29): val CRDA
+0.010 and +0.012 in two fine-tunes with pseudo-labels or renders, +0.001 alone; rendered crops -0.020 to -0.048
in all three, greyscale val +0.008 to -0.052: not in the shipped model's recipe. Bad input: one line naming the
folder or file, exit status 2.
"""

from __future__ import annotations

import argparse
import json
import shutil
import sys
from dataclasses import dataclass
from pathlib import Path

import cv2
import numpy as np
from tqdm import tqdm

from export.conditions import draw_label
from export.data import list_pairs, read_label
from lab.labels import label_rows
from lab.metrics import rows_through_one_point

SIZE = 512  # px: labels are redrawn at CRDLD's image size
SHIFT_AT_Y = 400.0  # px of SIZE: where a row's move is measured (the lower image, which CRDA scores)


@dataclass(frozen=True)
class Refit:
    """One label's outcome: ``label`` the redrawn (SIZE, SIZE) uint8 0/255 mask, or None where the label is
    kept as drawn (``reason`` says why); ``shifts_px`` each row's move at y = SHIFT_AT_Y."""

    label: np.ndarray | None
    reason: str
    shifts_px: tuple[float, ...] = ()


def _drawn_extent(ys: np.ndarray, xs: np.ndarray, row, near_px: float = 6.0) -> tuple[float, float] | None:
    """(y_min, y_max) of the label pixels (``ys``, ``xs``: the label's on pixels) within ``near_px`` of ``row``'s
    line, px; None with none."""
    near = np.abs(xs - np.asarray(row.x_at(ys.astype(np.float64)))) <= near_px
    return (float(ys[near].min()), float(ys[near].max())) if near.any() else None


def refit_label(label: np.ndarray, max_shift_px: float = 12.0, lines: str = "meet",
                extent: str = "border") -> Refit:
    """Redraw one (SIZE, SIZE) {0, 1} label's rows: its straight rows through their common vanishing point
    (``lines="meet"``) or each on its own line (``"own"``), over the label fit's or the drawn extent.

    Parameters
    ----------
    label : (512, 512) ndarray
        uint8 {0, 1} (or 0..255) row mask, white rows on black (``export.data.read_label``).
    max_shift_px : float
        The largest move of any row at y = 400 px that is still taken as a refit, px.
    lines : {"meet", "own"}
        ``meet``: the rows redrawn through their common point; ``own``: each row keeps its own least-squares
        line (only the extent can change: with ``extent="border"``, the label's rows drawn out to the border).
    extent : {"border", "drawn"}
        ``border``: each row over the label fit's extent, continued to the image border as CRDA's ground
        truth is; ``drawn``: only over the image rows the annotator drew it (its own pixels' y range).

    Returns
    -------
    Refit

    Examples
    --------
    >>> import cv2, numpy as np
    >>> lab = np.zeros((512, 512), np.uint8)
    >>> for xb, xt in ((60, 236), (256, 262), (452, 276)):  # three lines that do not quite meet
    ...     _ = cv2.line(lab, (xb, 511), (xt, 0), 1, 7)
    >>> out = refit_label(lab)
    >>> out.reason, [round(s, 1) for s in out.shifts_px]
    ('redrawn', [2.3, 4.5, 2.2])
    >>> refit_label(lab, max_shift_px=1.0).label is None  # a move past the bound keeps the hand-drawn label
    True
    """
    if lines not in ("meet", "own") or extent not in ("border", "drawn"):
        raise ValueError(f"refit_label: lines {lines!r} / extent {extent!r} (expected meet|own, border|drawn)")
    rows = label_rows(label)
    if lines == "meet":
        met = rows_through_one_point(rows, SIZE, SIZE)
        if met is None or len(met) != len(rows):
            return Refit(None, "fewer than 3 rows or a curved one" if met is None else "a redrawn row leaves the image")
    else:
        if not rows:
            return Refit(None, "no rows")
        met = rows
    on_ys, on_xs = np.nonzero(label > 0) if extent == "drawn" else (None, None)  # once for every row
    polylines, shifts = [], []
    for old, new in zip(rows, met, strict=True):
        lo, hi = float(old.points[:, 1].min()), float(old.points[:, 1].max())
        if extent == "drawn":
            drawn = _drawn_extent(on_ys, on_xs, old)
            if drawn is None:
                return Refit(None, "a row without pixels of its own")
            lo, hi = max(lo, drawn[0]), min(hi, drawn[1])
        keep = (new.points[:, 1] >= lo) & (new.points[:, 1] <= hi)
        if keep.sum() < 2:
            return Refit(None, "a redrawn row leaves the image")
        pts = new.points[keep]
        if extent == "drawn":  # the exact drawn ends, not the nearest polyline samples inside them
            ends = np.array([[float(new.x_at(hi)), hi], [float(new.x_at(lo)), lo]], np.float32)
            pts = np.concatenate([ends[:1], pts, ends[1:]])
        polylines.append(pts)
        shifts.append(abs(float(new.x_at(SHIFT_AT_Y)) - float(old.x_at(SHIFT_AT_Y))))
    if max(shifts) > max_shift_px:
        return Refit(None, f"a row would move {max(shifts):.1f} px > {max_shift_px:g} px", tuple(shifts))
    return Refit(draw_label(polylines, (SIZE, SIZE)), "redrawn", tuple(shifts))


def _link(link: Path, target: Path) -> None:
    if link.is_symlink() and link.resolve() == target.resolve():
        return
    link.symlink_to(target.resolve(), target_is_directory=True)


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(prog="edge-refit", description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--data", type=Path, default=Path("../shared/crdld"), help="CRDLD-style root with train/ and val/")
    ap.add_argument("--out", type=Path, required=True, help="new root (train/label refitted; train/image, val linked)")
    ap.add_argument("--max-shift-px", type=float, default=12.0,
                    help="keep a label as drawn where the refit moves a row more than this at y = 400 of 512 px")
    ap.add_argument("--lines", choices=("meet", "own"), default="meet",
                    help="meet: rows redrawn through their common point (default); own: each row's own line")
    ap.add_argument("--extent", choices=("border", "drawn"), default="border",
                    help="border: rows continued to the image border as CRDA's ground truth (default); "
                         "drawn: only where the annotator drew them")
    ap.add_argument("--no-progress", action="store_true")
    a = ap.parse_args(argv)
    try:
        pairs = list_pairs(a.data / "train")
        if not (a.data / "val").is_dir():
            raise FileNotFoundError(f"{a.data}: no val/ folder")
    except FileNotFoundError as e:
        print(f"edge-refit: {e}", file=sys.stderr)
        return 2
    if not pairs:
        print(f"edge-refit: {a.data / 'train'}: no labelled images", file=sys.stderr)
        return 2
    if not a.max_shift_px > 0:
        print("edge-refit: --max-shift-px must be > 0", file=sys.stderr)
        return 2
    lab_dir = a.out / "train" / "label"
    if lab_dir.exists() and any(lab_dir.iterdir()):
        print(f"edge-refit: {lab_dir}: not empty (choose a new --out)", file=sys.stderr)
        return 2
    refits = []  # every label read and refitted before anything is written: a bad one leaves no half-made root
    for _, lp in tqdm(pairs, desc="edge-refit", disable=a.no_progress, file=sys.stderr):
        try:
            refits.append(refit_label(read_label(lp, (SIZE, SIZE)), a.max_shift_px, a.lines, a.extent))
        except ValueError as e:  # an unreadable label
            print(f"edge-refit: {e}", file=sys.stderr)
            return 2
    try:
        lab_dir.mkdir(parents=True, exist_ok=True)
        _link(a.out / "train" / "image", a.data / "train" / "image")
        _link(a.out / "val", a.data / "val")
    except OSError as e:
        print(f"edge-refit: {a.out}: {e.strerror or e}", file=sys.stderr)
        return 2
    redrawn, shifts = 0, []
    with open(a.out / "refit.jsonl", "w") as log:
        for (img, lp), r in zip(pairs, refits, strict=True):
            if r.label is None:
                shutil.copyfile(lp, lab_dir / f"{img.stem}{lp.suffix}")
            else:
                cv2.imwrite(str(lab_dir / f"{img.stem}.png"), r.label)
                redrawn += 1
                shifts += r.shifts_px
            log.write(json.dumps({"image": img.name, "redrawn": r.label is not None, "reason": r.reason,
                                  "shifts_px": [round(s, 2) for s in r.shifts_px]}) + "\n")
    med = f"; median row move at y = 400 px {np.median(shifts):.1f} px" if shifts else ""
    how = {"meet": "through one point", "own": "on their own lines"}[a.lines]
    print(f"edge-refit: {redrawn} of {len(pairs)} train labels redrawn {how} ({a.extent} extent){med}; train with "
          f"edge-train --data {a.out}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
