"""CRDLD loading and field augmentation for training (numpy/OpenCV; torch only at the Dataset edge).

Images are BGR uint8 (OpenCV order) until ``edge.inference.preprocess`` turns them into the
model tensor, so training and the edge runtime share one preprocessing function.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from pathlib import Path

import cv2
import numpy as np

from edge.source import IMAGE_EXTENSIONS, natural_key
from edge.tiling import scale_interpolation
from export.conditions import draw_label, random_camera, random_hard_sun, random_mount, warp_mount

_LABEL_EXTS = tuple(sorted(IMAGE_EXTENSIONS))  # label suffixes tried after the image's own


def _list_images(folder: Path) -> list[Path]:
    """The image files of ``folder`` (``edge.source.IMAGE_EXTENSIONS``), in natural name order."""
    return sorted((p for p in folder.iterdir() if p.suffix.lower() in IMAGE_EXTENSIONS), key=lambda p: natural_key(p.name))


def list_labelled(data_dir: Path) -> list[tuple[Path, Path | None]]:
    """(image, label or None) of a CRDLD-style folder with image/ and label/, in natural name order."""
    img_dir, lab_dir = data_dir / "image", data_dir / "label"
    if not img_dir.is_dir():
        raise FileNotFoundError(f"{data_dir}: no image/ folder")
    out = []
    for p in _list_images(img_dir):
        lab = next((lab_dir / (p.stem + e) for e in (p.suffix, *_LABEL_EXTS) if (lab_dir / (p.stem + e)).is_file()), None)
        out.append((p, lab))
    return out



def list_pairs(split_dir: Path) -> list[tuple[Path, Path]]:
    """(image, label) pairs of a CRDLD-style split folder with image/ and label/ inside
    (images without a label are left out)."""
    if not (Path(split_dir) / "label").is_dir():
        raise FileNotFoundError(f"{split_dir}: expected image/ and label/ folders")
    return [(img, lab) for img, lab in list_labelled(Path(split_dir)) if lab is not None]


def read_label(path: Path, size: tuple[int, int]) -> np.ndarray:
    """Label image -> (H, W) uint8 {0, 1} at ``size`` (w, h): ``lab.labels.binary_label`` (resize
    linear, threshold at 127; a 0/1 or dark label is stretched to white first)."""
    from lab.labels import binary_label

    lab = cv2.imread(str(path), cv2.IMREAD_GRAYSCALE)
    if lab is None:
        raise ValueError(f"{path}: unreadable label image")
    return binary_label(lab, size)


def load_split(split_dir: Path, size: int = 512, limit: int | None = None) -> tuple[np.ndarray, np.ndarray]:
    """All pairs of a split in memory: images (N, size, size, 3) BGR uint8, labels (N, size, size) {0,1}."""
    pairs = list_pairs(split_dir)[:limit]
    imgs = np.empty((len(pairs), size, size, 3), np.uint8)
    labs = np.empty((len(pairs), size, size), np.uint8)
    for i, (ip, lp) in enumerate(pairs):
        imgs[i] = _read_image(ip, size)
        labs[i] = read_label(lp, (size, size))
    return imgs, labs


def _read_image(path: Path, size: int) -> np.ndarray:
    """One image as (size, size, 3) BGR uint8 (area-resized when it is not that size already); ValueError naming
    the file when it does not read."""
    im = cv2.imread(str(path), cv2.IMREAD_COLOR)
    if im is None:
        raise ValueError(f"{path}: unreadable image")
    return cv2.resize(im, (size, size), interpolation=cv2.INTER_AREA) if im.shape[:2] != (size, size) else im


def load_images(folder: Path, size: int = 512, limit: int | None = None) -> np.ndarray:
    """The images of ``folder`` (its image/ subfolder if it has one), natural name order, resized to
    (N, size, size, 3) BGR uint8 as ``load_split``'s; ValueError naming the file that does not read."""
    folder = Path(folder)
    img_dir = folder / "image" if (folder / "image").is_dir() else folder
    if not img_dir.is_dir():
        raise FileNotFoundError(f"{folder}: no such folder")
    paths = _list_images(img_dir)[:limit]
    imgs = np.empty((len(paths), size, size, 3), np.uint8)
    for i, p in enumerate(paths):
        imgs[i] = _read_image(p, size)
    return imgs


@dataclass(frozen=True)
class AugmentSpec:
    """Probabilities and ranges of the field augmentation (all applied on BGR uint8)."""

    out_size: int = 256
    crop_area: tuple[float, float] = (0.35, 1.0)      # share of the source area kept
    crop_aspect: tuple[float, float] = (0.45, 1.4)    # crop w/h in source px; 0.56 ~ a 512 tile of a 16:9 frame
    rotate_deg: float = 8.0
    hflip: float = 0.5
    hue_shift: float = 0.15                           # p of a large hue rotation (other crops / cameras)
    hue_small: int = 8                                # +- OpenCV hue units (0..180) always
    saturation: tuple[float, float] = (0.5, 1.5)
    brightness: tuple[float, float] = (0.6, 1.4)
    contrast: tuple[float, float] = (0.7, 1.3)
    grey: float = 0.08
    shadow: float = 0.35
    blur: float = 0.25
    noise: float = 0.3
    plant_size: float = 0.2                           # p of dilating/eroding the green plants
    jpeg: float = 0.3
    mount: float = 0.0                                # p of a random other mount (homography, needs rows)
    hard_sun: float = 0.0                             # p of sharp cast shadows / over-exposure / glare
    camera: float = 0.0                               # p of dusk, white balance, NIR-like, motion blur, low res, ...
    area_views: bool = False                          # area-average views that shrink their source (as run time); off: bilinear (the shipped lineage)
    label_size: int | None = None                     # label side, px (None: out_size; half of it behind a fold stem)


def label_rows(labs: np.ndarray) -> list[list[np.ndarray]]:
    """Row polylines (px, near -> far) fitted from each label (``lab.metrics.gt_rows_from_label``), for
    the mount augmentation, which moves rows as lines and redraws them."""
    from lab.metrics import gt_rows_from_label

    return [[r.points for r in gt_rows_from_label(lab)] for lab in labs]


def _pixel_scale(kx: float, ky: float) -> np.ndarray:
    """3 x 3 map of an image resized by (kx, ky), pixel centres kept: x' = (x + 0.5) kx - 0.5."""
    return np.array([[kx, 0, 0.5 * kx - 0.5], [0, ky, 0.5 * ky - 0.5], [0, 0, 1]], np.float64)


def _warp_shrunk(img: np.ndarray, mm: np.ndarray, s: int, kx: float = 1.0, ky: float = 1.0) -> np.ndarray:
    """``img`` through the affine map ``mm`` (2 x 3, source px -> output px) into an s x s view, area
    averaged where the view shrinks the source as the runtime's frames are (kx, ky: output px per
    source px along x, y; 1 = a plain bilinear warp).

    ``cv2.warpAffine`` has no area averaging (it takes ``INTER_AREA`` as bilinear), so where
    ``edge.tiling.scale_interpolation`` would area-average a frame, the source is first resized with
    ``INTER_AREA`` by the shrink factors (pixel centres kept: x' = (x + 0.5) k - 0.5), then warped
    bilinearly at about one to one. Area averaging is ``AugmentSpec.area_views`` (``edge-train
    --area-views``); off by default, the views every shipped model was trained on (measured: no gain in
    a 4-epoch fine-tune, docs/experiments.md).
    """
    h, w = img.shape[:2]
    rw, rh = max(1, round(w * min(1.0, kx))), max(1, round(h * min(1.0, ky)))
    if scale_interpolation(w, h, rw, rh) == cv2.INTER_AREA:
        fx, fy = rw / w, rh / h
        img = cv2.resize(img, (rw, rh), interpolation=cv2.INTER_AREA)
        mm = (np.vstack([mm, [0.0, 0.0, 1.0]]) @ np.linalg.inv(_pixel_scale(fx, fy)))[:2]
    return cv2.warpAffine(img, mm, (s, s), flags=cv2.INTER_LINEAR, borderMode=cv2.BORDER_REFLECT_101)


def _random_crop(img: np.ndarray, lab: np.ndarray, spec: AugmentSpec, rng: np.random.Generator):
    h, w = lab.shape
    for _ in range(10):
        area = rng.uniform(*spec.crop_area) * h * w
        aspect = math.exp(rng.uniform(math.log(spec.crop_aspect[0]), math.log(spec.crop_aspect[1])))
        cw, ch = int(round(math.sqrt(area * aspect))), int(round(math.sqrt(area / aspect)))
        if 32 <= cw <= w and 32 <= ch <= h:
            break
    else:
        cw, ch = w, h
    # Bias crops towards the lower image: the robot's rows of interest are near the bottom.
    x0 = int(rng.integers(0, w - cw + 1))
    y0 = int(h - ch - min(h - ch, abs(rng.normal(0, 0.5)) * (h - ch)))
    angle = rng.uniform(-spec.rotate_deg, spec.rotate_deg)
    cx, cy = x0 + cw / 2, y0 + ch / 2
    s = spec.out_size
    m = cv2.getRotationMatrix2D((cx, cy), angle, 1.0)
    # map the crop rectangle to the output square
    scale = np.array([[s / cw, 0, 0], [0, s / ch, 0]], np.float64)
    shift = np.array([[1, 0, -x0], [0, 1, -y0], [0, 0, 1]], np.float64)
    mm = scale @ shift @ np.vstack([m, [0, 0, 1]])
    # without area_views: bilinear, aliased where it shrinks by more than 4/3 (the shipped lineage)
    img_o = _warp_shrunk(img, mm, s, *((s / cw, s / ch) if spec.area_views else (1.0, 1.0)))
    ls = spec.label_size or s  # the label at its own side: the same crop, mapped to ls px
    ml = mm if ls == s else (_pixel_scale(ls / s, ls / s) @ np.vstack([mm, [0.0, 0.0, 1.0]]))[:2]
    lab_o = cv2.warpAffine(lab.astype(np.float32), ml, (ls, ls), flags=cv2.INTER_LINEAR, borderMode=cv2.BORDER_REFLECT_101)
    # keep thin lines alive when shrinking: a pixel counts as row when >= 1/4 covered
    return img_o, (lab_o >= 0.25).astype(np.uint8)


def _shadow(img: np.ndarray, rng: np.random.Generator) -> np.ndarray:
    h, w = img.shape[:2]
    n = int(rng.integers(3, 7))
    cx, cy = rng.uniform(0, w), rng.uniform(0, h)
    r = rng.uniform(0.2, 0.8) * max(h, w)
    ang = np.sort(rng.uniform(0, 2 * np.pi, n))
    pts = np.stack([cx + r * np.cos(ang) * rng.uniform(0.5, 1.5, n), cy + r * np.sin(ang) * rng.uniform(0.5, 1.5, n)], 1)
    m = np.zeros((h, w), np.float32)
    cv2.fillPoly(m, [pts.astype(np.int32)], 1.0)
    k = int(rng.integers(3, 30)) * 2 + 1
    m = cv2.GaussianBlur(m, (k, k), 0)
    dark = rng.uniform(0.35, 0.75)
    return np.clip(img * (1 - (1 - dark) * m[..., None]), 0, 255).astype(np.uint8)


def _plant_size(img: np.ndarray, rng: np.random.Generator) -> np.ndarray:
    """Grow or shrink green vegetation: morphological op on the pixels of high excess green."""
    f = img.astype(np.int16)
    exg = 2 * f[..., 1] - f[..., 0] - f[..., 2]
    veg = (exg > 20).astype(np.uint8)
    k = cv2.getStructuringElement(cv2.MORPH_ELLIPSE, (int(rng.integers(2, 5)) * 2 + 1,) * 2)
    if rng.random() < 0.5:
        veg2 = cv2.dilate(veg, k)
        src = cv2.dilate(img * veg[..., None], k)
        add = (veg2 > 0) & (veg == 0)
        out = img.copy()
        out[add] = src[add]
        return out
    veg2 = cv2.erode(veg, k)
    rem = (veg > 0) & (veg2 == 0)
    soil = cv2.medianBlur(img, 9)
    out = img.copy()
    out[rem] = soil[rem]
    return out


def augment_geometry(img: np.ndarray, lab: np.ndarray, spec: AugmentSpec, rng: np.random.Generator,
                     rows: list[np.ndarray] | None = None) -> tuple[np.ndarray, np.ndarray]:
    """The scene part of one random view: another mount (with ``rows``), crop, aspect, rotation, flip and
    plant size; image and label move together. Returns (out, out, 3) uint8 and (L, L) {0, 1}, L =
    ``spec.label_size`` or out."""
    if spec.mount > 0 and rows is not None and len(rows) >= 2 and rng.random() < spec.mount:
        img, moved = warp_mount(img, rows, random_mount(rng), rng)
        lab = (draw_label(moved, (lab.shape[1], lab.shape[0])) > 127).astype(np.uint8)
    img, lab = _random_crop(img, lab, spec, rng)
    if rng.random() < spec.hflip:
        img, lab = img[:, ::-1], lab[:, ::-1]
    if rng.random() < spec.plant_size:
        img = _plant_size(np.ascontiguousarray(img), rng)
    return np.ascontiguousarray(img), np.ascontiguousarray(lab)


def augment_appearance(img: np.ndarray, spec: AugmentSpec, rng: np.random.Generator) -> np.ndarray:
    """The camera-and-light part of one random view (the label is unchanged): hue, saturation, contrast,
    brightness, white balance, soft shadows, hard sun, other cameras, greyscale, blur, noise, JPEG."""
    hsv = cv2.cvtColor(np.ascontiguousarray(img), cv2.COLOR_BGR2HSV).astype(np.float32)
    dh = rng.integers(-spec.hue_small, spec.hue_small + 1)
    if rng.random() < spec.hue_shift:
        dh += rng.integers(-40, 41)
    hsv[..., 0] = (hsv[..., 0] + dh) % 180
    hsv[..., 1] *= rng.uniform(*spec.saturation)
    img = cv2.cvtColor(np.clip(hsv, 0, 255).astype(np.uint8), cv2.COLOR_HSV2BGR)
    f = img.astype(np.float32)
    mean = f.mean()
    f = (f - mean) * rng.uniform(*spec.contrast) + mean
    f *= rng.uniform(*spec.brightness)
    f *= rng.uniform(0.9, 1.1, 3)  # white balance
    img = np.clip(f, 0, 255).astype(np.uint8)
    if rng.random() < spec.shadow:
        img = _shadow(img, rng)
    if spec.hard_sun > 0 and rng.random() < spec.hard_sun:
        img = random_hard_sun(img, rng)
    if spec.camera > 0 and rng.random() < spec.camera:
        img = random_camera(img, rng)
    if rng.random() < spec.grey:
        img = cv2.cvtColor(cv2.cvtColor(img, cv2.COLOR_BGR2GRAY), cv2.COLOR_GRAY2BGR)
    if rng.random() < spec.blur:
        k = int(rng.integers(1, 3)) * 2 + 1
        img = cv2.GaussianBlur(img, (k, k), 0)
    if rng.random() < spec.noise:
        img = np.clip(img + rng.normal(0, rng.uniform(3, 12), img.shape), 0, 255).astype(np.uint8)
    if rng.random() < spec.jpeg:
        ok, buf = cv2.imencode(".jpg", img, [cv2.IMWRITE_JPEG_QUALITY, int(rng.integers(40, 90))])
        img = cv2.imdecode(buf, cv2.IMREAD_COLOR)
    return np.ascontiguousarray(img)


def augment(img: np.ndarray, lab: np.ndarray, spec: AugmentSpec, rng: np.random.Generator,
            rows: list[np.ndarray] | None = None) -> tuple[np.ndarray, np.ndarray]:
    """One random field-like view: ``augment_geometry`` (another mount with ``rows``, crop, aspect,
    rotation, flip, plant size), then ``augment_appearance`` (light and camera; hard sun and other
    cameras when their probabilities are set), drawing from ``rng`` in that order.

    img: (H, W, 3) BGR uint8; lab: (H, W) {0, 1}; rows: the label's row polylines (``label_rows``).
    Returns (out, out, 3) uint8 and (L, L) {0, 1}, L = ``spec.label_size`` or out.
    """
    img, lab = augment_geometry(img, lab, spec, rng, rows)
    return augment_appearance(img, spec, rng), lab


def eval_view(img: np.ndarray, lab: np.ndarray, size: int, label_size: int | None = None) -> tuple[np.ndarray, np.ndarray]:
    """Deterministic view for validation: the whole image resized to the model input, the label to
    ``label_size`` (default ``size``; the output side behind a fold stem)."""
    im = cv2.resize(img, (size, size), interpolation=cv2.INTER_AREA)
    ls = label_size or size
    lb = cv2.resize(lab.astype(np.float32), (ls, ls), interpolation=cv2.INTER_AREA)
    return im, (lb >= 0.25).astype(np.uint8)
