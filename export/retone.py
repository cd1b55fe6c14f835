"""Training sets of rendered frames on a real field's surface (``lab.surface.retone``), labels unchanged.

    python -m export.retone --data /work/data/render-dr1 --ref ../shared/crdld/train --out /work/data/render-dr1-tone

For a frame picked with probability ``--share`` (seeded), one real reference image is drawn (one whose plants
cover at most ``--max-cover`` of the frame) and flipped half the time; the frame keeps its geometry, leaves and
light and takes the reference's soil and plant colours. ``OUT/label`` is a symbolic link to the source labels, the
frames not picked are linked as they are, and ``OUT/retone.jsonl`` names each frame's reference. Train with
``edge-train --extra OUT``. Measured (docs/experiments.md, round 35): sparse1's recipe on half-re-toned renders
moved val CRDA +0.001, greyscale val +0.011, the suite's real conditions +0.002 and its rendered crops -0.018, and
did not help on the rendered crops on real soil either: not in the shipped model's recipe. Bad input: one line
naming the folder or file, exit status 2.
"""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path

import cv2
import numpy as np
from tqdm import tqdm

from export.data import _list_images, _read_image
from lab.surface import MAX_COVER, references, retone


def _link(link: Path, target: Path, is_dir: bool = False) -> None:
    link.symlink_to(target.resolve(), target_is_directory=is_dir)


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(prog="edge-retone", description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--data", type=Path, required=True, help="rendered set with image/ and label/ (edge-render-set)")
    ap.add_argument("--ref", type=Path, default=Path("../shared/crdld/train"),
                    help="real images (a folder, or one with image/ inside) whose soil and plants are borrowed")
    ap.add_argument("--out", type=Path, required=True, help="new set: image/ (re-toned or linked), label/ linked")
    ap.add_argument("--share", type=float, default=0.5, help="share of the frames re-toned (the rest linked as rendered)")
    ap.add_argument("--max-cover", type=float, default=MAX_COVER, help="references whose plants cover more are not drawn")
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--no-progress", action="store_true")
    a = ap.parse_args(argv)
    if not 0.0 <= a.share <= 1.0 or not 0.0 < a.max_cover <= 1.0:
        print("edge-retone: --share must be in [0, 1] and --max-cover in (0, 1]", file=sys.stderr)
        return 2
    frames_dir, ref_dir = a.data / "image", a.ref / "image" if (a.ref / "image").is_dir() else a.ref
    for d in (frames_dir, a.data / "label", ref_dir):
        if not d.is_dir():
            print(f"edge-retone: {d}: no such folder", file=sys.stderr)
            return 2
    if a.out.exists() and any(a.out.iterdir()):
        print(f"edge-retone: {a.out}: not empty (choose a new --out)", file=sys.stderr)
        return 2
    paths = _list_images(ref_dir)
    try:  # every reference read once, at 512 px, before anything is written
        real = [_read_image(p, 512) for p in paths]
    except ValueError as e:
        print(f"edge-retone: {e}", file=sys.stderr)
        return 2
    refs = [(paths[i].name, real[i]) for i in references(real, a.max_cover)]
    frames = _list_images(frames_dir)
    if not frames or not refs:
        print(f"edge-retone: {frames_dir if not frames else ref_dir}: no usable images", file=sys.stderr)
        return 2
    rng = np.random.default_rng(a.seed)
    (a.out / "image").mkdir(parents=True)
    _link(a.out / "label", a.data / "label", is_dir=True)
    done = 0
    with open(a.out / "retone.jsonl", "w") as log:
        for p in tqdm(frames, desc="edge-retone", disable=a.no_progress, file=sys.stderr):
            pick, k, flip = rng.random() < a.share, int(rng.integers(len(refs))), bool(rng.random() < 0.5)
            if not pick:
                _link(a.out / "image" / p.name, p)
                log.write(json.dumps({"frame": p.name, "ref": None}) + "\n")
                continue
            im = cv2.imread(str(p), cv2.IMREAD_COLOR)
            if im is None:
                print(f"edge-retone: {p}: unreadable image", file=sys.stderr)
                return 2
            name, real = refs[k]
            out = retone(im, real[:, ::-1] if flip else real)
            cv2.imwrite(str(a.out / "image" / f"{p.stem}.jpg"), out, [cv2.IMWRITE_JPEG_QUALITY, 92])
            log.write(json.dumps({"frame": p.name, "ref": name, "flip": flip}) + "\n")
            done += 1
    print(f"edge-retone: {done} of {len(frames)} frames re-toned from {len(refs)} references; "
          f"train with edge-train --extra {a.out}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
