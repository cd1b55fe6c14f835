"""Rendered frames re-toned with a real field's soil and plant colours, for training.

    python -m export.retone --data /work/data/render-dr1 --ref ../shared/crdld/train --out /work/data/render-dr1-tone

The renderer's frames have exact labels and any geometry (crop, spacing, mount, canopy), but their look is
stylised: saturated flat-shaded leaves on a reddish procedural soil (docs/experiments.md: every render lever
bought rendered-crop CRDA with real-image CRDA). This keeps each frame's geometry, leaves and light and gives it
a real frame's surface: for a frame picked with probability ``--share`` (seeded), one real reference image is
drawn; its soil, with the plants painted out (soil copied from beside them), replaces the render's soil under the render's own
shading (a median-filtered luminance over its sunlit level, so cast shadows keep their edges), and the render's leaf pixels take
the reference's plant colours (mean and spread per CIE L*a*b* channel, Reinhard et al. 2001). Vegetation on both
sides is excess green over Otsu's threshold (``lab.baseline.excess_green``); a sky (a bluish region touching the
top border) is left as rendered. References whose plants cover more than ``--max-cover`` of the frame are not
drawn: their painted-out soil would be mostly smear.

``OUT/label`` is a symbolic link to the source labels, the frames not picked are linked as they are, and
``OUT/retone.jsonl`` names each frame's reference. Train with ``edge-train --extra OUT``. Bad input: one line
naming the folder or file, exit status 2.

Examples
--------
>>> import numpy as np
>>> render = np.full((64, 64, 3), (40, 60, 120), np.uint8); render[:, 28:36] = (30, 200, 60)
>>> real = np.full((64, 64, 3), (110, 115, 120), np.uint8); real[:, 10:14] = (40, 170, 150)
>>> out = retone(render, real)
>>> bool(abs(int(out[5, 5, 0]) - 110) < 12), bool(out[5, 32, 1] > out[5, 32, 0])
(True, True)
"""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path

import cv2
import numpy as np
from tqdm import tqdm

from export.data import _list_images
from lab.baseline import excess_green

_SHADE_KERNEL = 15  # px at 512: the median filter that takes the soil's texture out of the render's luminance


def vegetation(bgr: np.ndarray, min_exg: float = 0.06) -> np.ndarray:
    """(H, W, 3) BGR uint8 -> (H, W) bool plant pixels: excess green over Otsu's threshold and over ``min_exg``
    (so a frame with hardly any plants does not split its soil in two), specks opened out."""
    exg = excess_green(bgr)
    u8 = cv2.normalize(exg, None, 0, 255, cv2.NORM_MINMAX).astype(np.uint8)
    _, veg = cv2.threshold(u8, 0, 255, cv2.THRESH_BINARY + cv2.THRESH_OTSU)
    veg[exg <= min_exg] = 0
    veg = cv2.morphologyEx(veg, cv2.MORPH_OPEN, cv2.getStructuringElement(cv2.MORPH_ELLIPSE, (3, 3)))
    return veg > 0


def sky(bgr: np.ndarray) -> np.ndarray:
    """(H, W) bool: the bright bluish region connected to the top border (a rendered horizon's sky), else empty."""
    f = bgr.astype(np.int16)
    blue = (f[..., 0] > f[..., 2] + 15) & (f[..., 0] >= f[..., 1]) & (f[..., 0] > 110)
    n, lab = cv2.connectedComponents(blue.astype(np.uint8), connectivity=4)
    top = np.unique(lab[0][blue[0]])
    return np.isin(lab, top[top > 0]) if n > 1 else np.zeros(blue.shape, bool)


def painted_soil(real: np.ndarray, veg: np.ndarray) -> np.ndarray:
    """``real`` (H, W, 3) BGR uint8 with its plant pixels ``veg`` (and a 2 px margin) painted out with soil: each
    hole pixel takes the first soil pixel of the same image at a few shifts (sideways first, then along the rows),
    the rest Telea inpainting; then every pixel greener than the soil's median (CIE a*) is set to that median, so
    no trace of the reference's own rows is left where the render's labels do not put one."""
    h, w = real.shape[:2]
    hole = cv2.dilate(veg.astype(np.uint8), np.ones((5, 5), np.uint8)) > 0
    out, todo = real.copy(), hole.copy()
    for dx, dy in ((23, 0), (-23, 0), (47, 0), (-47, 0), (0, 31), (0, -31), (71, 17), (-71, -17)):
        src = np.roll(real, (dy, dx), axis=(0, 1))
        ok = todo & ~np.roll(hole, (dy, dx), axis=(0, 1))
        out[ok] = src[ok]
        todo &= ~ok
    if todo.any():
        out = cv2.inpaint(out, todo.astype(np.uint8) * 255, 5, cv2.INPAINT_TELEA)
    lab = cv2.cvtColor(out, cv2.COLOR_BGR2LAB)
    a = lab[..., 1]
    med = np.uint8(np.median(a[~hole])) if (~hole).any() else np.uint8(128)
    lab[..., 1] = np.maximum(a, med)
    return cv2.cvtColor(lab, cv2.COLOR_LAB2BGR)


def _lab_stats(lab: np.ndarray, pick: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    px = lab[pick].reshape(-1, 3)
    return px.mean(axis=0), px.std(axis=0) + 1e-3


def retone(render: np.ndarray, real: np.ndarray, min_plant_px: int = 50) -> np.ndarray:
    """``render`` (H, W, 3) BGR uint8 with ``real``'s soil (painted out, under the render's shading) and plant colours.

    ``real`` is resized to the render's size (and may be flipped by the caller). Leaves keep their shape and shading
    (their L*a*b* values are moved to the real plants' mean and spread, the spread ratio held to 0.5-2); soil pixels
    become the real soil (its green painted out) times the render's soil shading over its sunlit level; sky pixels are kept.
    """
    if render.ndim != 3 or render.shape[2] != 3 or render.dtype != np.uint8:
        raise ValueError(f"expected (H, W, 3) uint8 BGR, got {render.shape} {render.dtype}")
    h, w = render.shape[:2]
    real = cv2.resize(real, (w, h), interpolation=cv2.INTER_AREA) if real.shape[:2] != (h, w) else real
    veg_r, veg_t, keep = vegetation(render), vegetation(real), sky(render)
    soil_r = ~veg_r & ~keep

    lum = cv2.cvtColor(render, cv2.COLOR_BGR2GRAY)
    shade = cv2.medianBlur(lum, _SHADE_KERNEL).astype(np.float32)
    lit = float(np.percentile(shade[soil_r], 80)) if soil_r.any() else 255.0  # the sunlit soil's level
    shade = np.clip(shade / max(lit, 1.0), 0.05, 1.3)
    soil = np.clip(painted_soil(real, veg_t).astype(np.float32) * shade[..., None], 0, 255)

    leaves = render.astype(np.float32)
    if veg_r.sum() >= min_plant_px and veg_t.sum() >= min_plant_px:
        lab_r = cv2.cvtColor(render, cv2.COLOR_BGR2LAB).astype(np.float32)
        mu_r, sd_r = _lab_stats(lab_r, veg_r)
        mu_t, sd_t = _lab_stats(cv2.cvtColor(real, cv2.COLOR_BGR2LAB).astype(np.float32), veg_t)
        moved = (lab_r - mu_r) * np.clip(sd_t / sd_r, 0.5, 2.0) + mu_t
        leaves = cv2.cvtColor(np.clip(moved, 0, 255).astype(np.uint8), cv2.COLOR_LAB2BGR).astype(np.float32)

    alpha = cv2.GaussianBlur(veg_r.astype(np.float32), (0, 0), 0.8)[..., None]
    out = alpha * leaves + (1 - alpha) * soil
    out[keep] = render[keep]
    return np.clip(out + 0.5, 0, 255).astype(np.uint8)


def _link(link: Path, target: Path, is_dir: bool = False) -> None:
    link.symlink_to(target.resolve(), target_is_directory=is_dir)


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(prog="edge-retone", description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--data", type=Path, required=True, help="rendered set with image/ and label/ (edge-render-set)")
    ap.add_argument("--ref", type=Path, default=Path("../shared/crdld/train"),
                    help="real images (a folder, or one with image/ inside) whose soil and plants are borrowed")
    ap.add_argument("--out", type=Path, required=True, help="new set: image/ (re-toned or linked), label/ linked")
    ap.add_argument("--share", type=float, default=0.5, help="share of the frames re-toned (the rest linked as rendered)")
    ap.add_argument("--max-cover", type=float, default=0.3, help="references whose plants cover more are not drawn")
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
    frames, refs = _list_images(frames_dir), []
    for p in _list_images(ref_dir):  # every reference read once, at 512 px, before anything is written
        im = cv2.imread(str(p), cv2.IMREAD_COLOR)
        if im is None:
            print(f"edge-retone: {p}: unreadable image", file=sys.stderr)
            return 2
        im = cv2.resize(im, (512, 512), interpolation=cv2.INTER_AREA)
        if vegetation(im).mean() <= a.max_cover:
            refs.append((p.name, im))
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
