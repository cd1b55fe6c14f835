"""edge-render-set: rendered training / test sets in the CRDLD layout, with exact row labels.

    edge-render-set --out /work/data/render-dr1 --profile dr --count 1000 --seed 1
    edge-render-set --out /tmp/suite-maize --profile maize --count 40 --seed 0

Writes ``out``/image/N.jpg (512x512 JPEG: a 16:9 frame squashed like CRDLD's), ``out``/label/N.png
(512x512 0/255: the row centre lines, 7 px wide like CRDLD's, continuous across gaps to the image
border) and ``out``/params.jsonl (field, mount, lens and pose of every frame). Every frame is a
function of (seed, profile, index) only, so the same command writes the same files.

Profiles
    ``dr``: domain randomisation for training: crop (sugar beet, maize, lettuce), growth stage up to
    the canopy nearly closed, wide canopies on narrow soil strips, many narrow rows of tiny seedlings,
    weeds, soil colour, light, sharp and soft shadows, glare, exposure, camera height 0.4-1.5 m, pitch
    15-50 deg, roll +-5 deg, HFOV 55-95 deg, curved rows.
    Fixed sets for the robustness suite (``lab.suite``), the CRDLD camera (0.6 m, 25 deg, D435i) with
    pose and light varied: ``maize``, ``lettuce``, ``beet-late`` (canopy nearly closed), ``wide-canopy``
    (wide plants, narrow soil strips), ``narrow-rows`` (a dozen or more rows of tiny seedlings),
    ``dense-weeds``; and ``other-cameras``: the ``sugar_beet`` field seen from random mounts (height
    0.4-1.5 m, pitch 15-50 deg, roll +-5 deg, HFOV 55-95 deg), the exact counterpart of the suite's
    homography conditions, including lenses wider than the CRDLD camera's.
    ``sparse``: randomised for training, the fields every model still fails on CRDLD val: young sugar
    beet (small plants, often missing, long gaps in the rows) among many stones and weeds, mostly under
    hard sun (sharp cast shadows, glare), seen from mounts near the CRDLD camera's (0.45-0.9 m,
    pitch 18-35 deg, roll +-3 deg, HFOV 60-80 deg).
    ``headland``: randomised for training, the end of the row: a ``dr`` field whose crop rows all end
    0.5-12 m ahead of the camera (``FieldParams.row_end_s``), bare soil and weeds beyond, so the label
    lines stop at the last plant of each row, as the end-of-row tracker reads the mask.
    Held-out crops for the suite (``lab.suite.HELD_OUT``; no randomised profile draws these crops): ``onion``
    (thin upright leaves, rows 0.35 m apart, plants 6 cm apart) and ``brassica`` (broad blue-green plants
    0.45 m apart along rows 0.6 m apart), the CRDLD camera, pose and light varied as for the fixed sets.

Labelled rows: as in CRDLD, the rows the robot works between: those whose straight fit meets the
image bottom within [-0.35 W, 1.35 W] (CRDLD labels 2-5 such rows per image and none near the horizon
edges).
"""

from __future__ import annotations

import argparse
import json
import math
import sys
import time
from pathlib import Path

import cv2
import numpy as np

from edge.config import CameraMount
from edge.source import Intrinsics
from export.conditions import LABEL_WIDTH_FRAC, cast_shadows, glare
from lab.render import Field, FieldParams, FieldRenderer, RenderError, _pose_on_field

# (append only: a profile's position seeds its frames)
PROFILES = ("dr", "maize", "lettuce", "beet-late", "wide-canopy", "narrow-rows", "dense-weeds", "other-cameras",
            "sparse", "headland", "onion", "brassica")
RENDER_SIZE = (640, 360)      # rendered frame (16:9), squashed to OUT_SIZE like CRDLD
OUT_SIZE = 512
BOTTOM_RANGE = (-0.35, 1.35)  # labelled rows: x at the image bottom within this share of the width


def _intrinsics(hfov_deg: float, size: tuple[int, int] = RENDER_SIZE) -> Intrinsics:
    w, h = size
    f = (w / 2) / math.tan(math.radians(hfov_deg) / 2)
    return Intrinsics(width=w, height=h, fx=f, fy=f, cx=(w - 1) / 2, cy=(h - 1) / 2)


def _soil(rng: np.random.Generator) -> tuple[int, int, int]:
    """Soil colour (BGR): browns, greys, reddish and pale sandy soils, dark wet peat."""
    kind = rng.integers(5)
    base = [(98, 103, 110), (60, 75, 95), (120, 135, 150), (70, 90, 130), (45, 50, 55)][kind]
    j = rng.uniform(0.8, 1.2) * rng.uniform(0.93, 1.07, 3)
    return tuple(int(np.clip(b * k, 20, 220)) for b, k in zip(base, j, strict=True))


def dr_sample(rng: np.random.Generator) -> tuple[FieldParams, CameraMount, float, float, dict]:
    """(field, mount, roll deg, hfov deg, extras) for one domain-randomised frame."""
    crop = str(rng.choice(["sugar_beet", "sugar_beet", "maize", "lettuce"]))
    stage = rng.random()
    spacing = float(rng.uniform(0.4, 0.8))
    if crop == "maize":
        spacing = float(rng.uniform(0.6, 0.9))
    pitch_m = float(rng.uniform(0.12, 0.35))
    scale = float(np.exp(rng.uniform(math.log(0.5), math.log(2.0))))
    mode = "normal"
    if stage < 0.15:                                     # many narrow rows of tiny seedlings
        mode = "narrow"
        spacing = float(rng.uniform(0.15, 0.3))
        scale, pitch_m = float(rng.uniform(0.25, 0.5)), float(rng.uniform(0.04, 0.1))
    elif stage < 0.35:                                   # late growth, canopy nearly closed / wide canopies
        mode = "canopy"
        scale = float(rng.uniform(2.0, 3.6)) * (0.6 if crop == "maize" else 1.0)
        pitch_m = float(rng.uniform(0.12, 0.25))
    params = FieldParams(
        crop=crop, row_spacing_m=spacing, plant_pitch_m=pitch_m, plant_scale=scale,
        radius_m=float(rng.choice([-1, 1]) * rng.uniform(15, 80)) if rng.random() < 0.2 else 0.0,
        across_jitter_m=float(rng.uniform(0.003, 0.03)) * min(1.0, spacing / 0.4),
        missing_prob=float(rng.uniform(0.0, 0.25)), gap_prob=float(rng.uniform(0.0, 0.3)),
        weeds_per_m2=float(np.exp(rng.uniform(math.log(0.2), math.log(40.0)))) if rng.random() < 0.8 else 0.0,
        weed_grass_share=float(rng.uniform(0, 1)), stones=float(rng.uniform(0.2, 2.0)),
        soil_bgr=_soil(rng), soil_contrast=float(rng.uniform(0.5, 1.6)),
        shadows=int(rng.integers(0, 4)), shadow_strength=float(rng.uniform(0.3, 0.8)),
        robot_shadow=bool(rng.random() < 0.2), tramline_every=int(rng.choice([0, 0, 0, 8, 12])),
        sun_azimuth_deg=float(rng.uniform(0, 360)), sun_elevation_deg=float(rng.uniform(12, 75)),
        exposure=float(np.exp(rng.uniform(math.log(0.55), math.log(1.5)))), noise_sigma=float(rng.uniform(1, 6)),
        max_plant_distance_m=20.0,
    )
    h = float(np.exp(rng.uniform(math.log(0.4), math.log(1.5))))
    pitch = float(rng.uniform(15, 50))
    hfov = float(rng.uniform(55, 95))
    mount = CameraMount(height_m=h, pitch_deg=pitch)
    return params, mount, float(rng.uniform(-5, 5)), hfov, {"mode": mode, "hard_sun": float(rng.random())}


def sparse_sample(rng: np.random.Generator) -> tuple[FieldParams, CameraMount, float, float, dict]:
    """(field, mount, roll deg, hfov deg, extras) for one ``sparse`` frame: young, gappy sugar beet among
    stones and weeds, near the CRDLD camera."""
    params = FieldParams(
        crop="sugar_beet", row_spacing_m=float(rng.uniform(0.42, 0.6)), plant_pitch_m=float(rng.uniform(0.1, 0.22)),
        plant_scale=float(rng.uniform(0.45, 1.0)), radius_m=0.0,
        across_jitter_m=float(rng.uniform(0.005, 0.025)), missing_prob=float(rng.uniform(0.1, 0.35)),
        gap_prob=float(rng.uniform(0.15, 0.5)), gap_length_m=(0.4, 2.0),
        weeds_per_m2=float(np.exp(rng.uniform(math.log(1.0), math.log(25.0)))) if rng.random() < 0.85 else 0.0,
        weed_grass_share=float(rng.uniform(0, 1)), stones=float(rng.uniform(1.2, 4.0)),
        soil_bgr=_soil(rng), soil_contrast=float(rng.uniform(0.8, 1.8)),
        shadows=int(rng.integers(0, 3)), shadow_strength=float(rng.uniform(0.3, 0.8)),
        robot_shadow=bool(rng.random() < 0.3), tramline_every=int(rng.choice([0, 0, 0, 8, 12])),
        sun_azimuth_deg=float(rng.uniform(0, 360)), sun_elevation_deg=float(rng.uniform(12, 60)),
        exposure=float(np.exp(rng.uniform(math.log(0.7), math.log(1.5)))), noise_sigma=float(rng.uniform(1, 5)),
        max_plant_distance_m=20.0,
    )
    mount = CameraMount(height_m=float(rng.uniform(0.45, 0.9)), pitch_deg=float(rng.uniform(18, 35)))
    return params, mount, float(rng.uniform(-3, 3)), float(rng.uniform(60, 80)), {"mode": "sparse",
                                                                                 "hard_sun": float(rng.random())}


HEADLAND_AHEAD_M = (0.5, 12.0)  # ``headland``: where the rows end, m of arc length ahead of the camera


def headland_sample(rng: np.random.Generator) -> tuple[FieldParams, CameraMount, float, float, dict]:
    """(field, mount, roll deg, hfov deg, extras) for one ``headland`` frame: a ``dr`` frame whose rows end
    ``extras["end_ahead_m"]`` ahead of the camera (``render_one`` sets ``row_end_s`` from the pose)."""
    params, mount, roll, hfov, extra = dr_sample(rng)
    return params, mount, roll, hfov, {**extra, "end_ahead_m": float(rng.uniform(*HEADLAND_AHEAD_M))}


# the randomised profiles: their sampler and the share of their frames with sharp cast shadows and glare (the fixed
# suite profiles get neither)
RANDOM_PROFILES = {"dr": (dr_sample, 0.25), "sparse": (sparse_sample, 0.6), "headland": (headland_sample, 0.25)}


_FIXED: dict[str, dict] = {
    "maize": dict(crop="maize", row_spacing_m=0.75, plant_pitch_m=0.15, plant_scale=0.8),
    "lettuce": dict(crop="lettuce", row_spacing_m=0.45, plant_pitch_m=0.3, plant_scale=1.0),
    "beet-late": dict(crop="sugar_beet", row_spacing_m=0.5, plant_pitch_m=0.16, plant_scale=4.2, missing_prob=0.03),
    "wide-canopy": dict(crop="sugar_beet", row_spacing_m=0.5, plant_pitch_m=0.12, plant_scale=3.2,
                        across_jitter_m=0.005),
    "narrow-rows": dict(crop="sugar_beet", row_spacing_m=0.2, plant_pitch_m=0.06, plant_scale=0.35,
                        across_jitter_m=0.004),
    "dense-weeds": dict(crop="sugar_beet", row_spacing_m=0.5, plant_pitch_m=0.18, plant_scale=1.0, weeds_per_m2=35.0),
    # held-out crops (no training profile renders them)
    "onion": dict(crop="onion", row_spacing_m=0.35, plant_pitch_m=0.06, plant_scale=1.0, across_jitter_m=0.008),
    "brassica": dict(crop="brassica", row_spacing_m=0.6, plant_pitch_m=0.45, plant_scale=1.5, missing_prob=0.04),
}


def fixed_sample(profile: str, rng: np.random.Generator) -> tuple[FieldParams, CameraMount, float, float, dict]:
    """A suite frame of ``profile``: the CRDLD camera, the profile's field, light and soil varied a little
    (``other-cameras``: the default sugar-beet field, the camera varied)."""
    if profile == "other-cameras":
        mount = CameraMount(height_m=float(np.exp(rng.uniform(math.log(0.4), math.log(1.5)))),
                            pitch_deg=float(rng.uniform(15, 50)))
        params = FieldParams(sun_azimuth_deg=float(rng.uniform(0, 360)), sun_elevation_deg=float(rng.uniform(25, 60)),
                             soil_bgr=_soil(rng), max_plant_distance_m=20.0)
        return params, mount, float(rng.uniform(-5, 5)), float(rng.uniform(55, 95)), {"mode": profile, "hard_sun": 1.0}
    p = dict(_FIXED[profile])
    p.update(sun_azimuth_deg=float(rng.uniform(0, 360)), sun_elevation_deg=float(rng.uniform(25, 60)),
             exposure=float(rng.uniform(0.85, 1.15)), soil_bgr=_soil(rng), max_plant_distance_m=20.0)
    return FieldParams(**p), CameraMount(height_m=0.6, pitch_deg=25.0), 0.0, 69.4, {"mode": profile, "hard_sun": 1.0}


def _cut_converging(lines: list[np.ndarray], min_gap_px: float) -> list[np.ndarray]:
    """Cut every labelled line above the image row where two adjacent lines come closer than ``min_gap_px``
    (far away, where the lines would merge into one blob; CRDLD's lines stop there too)."""
    if len(lines) < 2:
        return lines
    ys = np.arange(0, OUT_SIZE, 2.0)
    xs, vis = [], []
    for p in lines:
        order = np.argsort(p[:, 1])
        y, x = p[order, 1], p[order, 0]
        xs.append(np.interp(ys, y, x))
        vis.append((ys >= y.min()) & (ys <= y.max()))
    xs_a, vis_a = np.array(xs), np.array(vis)
    x_sorted = np.where(vis_a, xs_a, np.nan)
    x_sorted = np.sort(x_sorted, axis=0)
    with np.errstate(invalid="ignore"):
        gaps = np.diff(x_sorted, axis=0)
    close = np.nan_to_num(gaps, nan=np.inf).min(axis=0) < min_gap_px
    bad = np.nonzero(close)[0]
    if len(bad) == 0:
        return lines
    y_cut = ys[bad.max()] + 2.0
    out = []
    for p in lines:
        keep = p[:, 1] >= y_cut
        if keep.sum() >= 1 and not keep.all():
            i = int(np.argmin(keep))            # first point (near -> far) beyond the cut
            if i > 0:
                a, b = p[i - 1], p[i]
                t = (a[1] - y_cut) / max(a[1] - b[1], 1e-9)
                p = np.vstack([p[:i], a + t * (b - a)])
            else:
                p = p[keep]
        elif not keep.any():
            continue
        if len(p) >= 2:
            out.append(p)
    return out


LABEL_HEIGHTS = ("ground", "canopy")


def render_one(profile: str, seed: int, index: int, end_ahead_m: float | None = None,
               label_height: str = "ground", labels_only: bool = False) -> tuple[np.ndarray | None, np.ndarray, dict]:
    """(image 512x512 BGR, label 512x512 0/255, params record) of frame ``index``. ``end_ahead_m`` (``headland``
    only) puts the rows' end that far ahead instead of the drawn distance, every other draw the same: e.g. 1000 m
    gives the frame's rows without their end. ``label_height``: ``ground`` draws each row's centre line on the
    ground (where the wheels are), ``canopy`` at the crop's mean leaf height (``PlantLook.mean_leaf_height_m``),
    where the visible row is: seen from above at an angle, a side row's leaves lie outward of its ground line by
    that height's parallax. The image is the same either way; ``labels_only`` skips it (None), for new labels of
    frames rendered before."""
    if label_height not in LABEL_HEIGHTS:
        raise ValueError(f"label_height must be one of {', '.join(LABEL_HEIGHTS)}, not {label_height!r}")
    rng = np.random.default_rng([seed, PROFILES.index(profile), index])
    sample, hard_sun_share = RANDOM_PROFILES.get(profile, (None, 0.0))
    params, mount, roll, hfov, extra = sample(rng) if sample else fixed_sample(profile, rng)
    if end_ahead_m is not None:
        if "end_ahead_m" not in extra:
            raise ValueError(f"end_ahead_m is for the headland profile, not {profile!r}")
        extra = {**extra, "end_ahead_m": float(end_ahead_m)}
    intr = _intrinsics(hfov)
    s = float(rng.uniform(2.0, 40.0))  # the camera's arc length along row 0, m
    if "end_ahead_m" in extra:
        params = params.model_copy(update={"row_end_s": s + extra["end_ahead_m"]})
    field = Field(params, seed=seed * 100003 + index)
    label_z = params.look.mean_leaf_height_m(params.plant_scale) if label_height == "canopy" else 0.0
    ren = FieldRenderer(field, intr, mount, label_height_m=label_z)
    pose = _pose_on_field(params, s, float(rng.uniform(-0.45, 0.45)) * params.row_spacing_m,
                          math.radians(float(rng.uniform(-8, 8))))
    if labels_only:
        img, truth = None, ren.truth(pose)
    else:
        rendered = ren.render(pose, frame=index)
        img, truth = rendered.bgr, rendered.truth
    w, h = intr.width, intr.height
    # roll about the optical axis = image rotation about the principal point; zoom so no corner is empty
    a = math.radians(abs(roll))
    zoom = math.cos(a) + (w / h) * math.sin(a)
    m = cv2.getRotationMatrix2D((intr.cx, intr.cy), roll, zoom)
    if roll != 0.0 and img is not None:
        img = cv2.warpAffine(img, m, (w, h), flags=cv2.INTER_LINEAR, borderMode=cv2.BORDER_REFLECT_101)
    lo, hi = BOTTOM_RANGE
    sx, sy = OUT_SIZE / w, OUT_SIZE / h
    lines = []
    ground = {row.index: row.x_bottom for row in truth.rows}
    if label_z:  # which rows are labelled is decided on the ground, as for ground labels: only where they are moves
        ren.label_height_m = 0.0
        ground = {row.index: row.x_bottom for row in ren.truth(pose).rows}
    for row in truth.rows:
        if not lo * w <= ground.get(row.index, np.nan) <= hi * w:
            continue
        p = row.points.astype(np.float64)
        p = np.column_stack([p, np.ones(len(p))]) @ m.T
        lines.append(np.column_stack([(p[:, 0] + 0.5) * sx - 0.5, (p[:, 1] + 0.5) * sy - 0.5]))
    lines = _cut_converging(lines, 2 * max(2, round(LABEL_WIDTH_FRAC * OUT_SIZE)))
    u = extra["hard_sun"]
    if img is not None:
        img = cv2.resize(img, (OUT_SIZE, OUT_SIZE), interpolation=cv2.INTER_AREA)
    if u < hard_sun_share and img is not None:  # hard sun: sharp cast shadows (poles, the robot) and glare
        img = cast_shadows(img, rng, n=int(rng.integers(1, 4)), darkness=float(rng.uniform(0.3, 0.6)),
                           edge_px=float(rng.uniform(0.5, 2.0)))
        if rng.random() < 0.4:
            img = glare(img, rng, float(rng.uniform(0.2, 0.7)), float(rng.uniform(0.0, 0.15)))
    lab = np.zeros((OUT_SIZE, OUT_SIZE), np.uint8)
    width = max(2, round(LABEL_WIDTH_FRAC * OUT_SIZE))
    for p in lines:
        cv2.polylines(lab, [np.round(p * 8).astype(np.int32)], False, 255, width, cv2.LINE_AA, 3)
    rec = {"index": index, "profile": profile, "field": params.model_dump(mode="json"),
           "mount": mount.model_dump(mode="json"), "roll_deg": round(roll, 3), "hfov_deg": round(hfov, 3),
           "pose": list(pose), "rows_labelled": len(lines), "rows_in_view": len(truth.rows),
           "label_height_m": round(label_z, 4), **extra}
    return img, lab, rec


def render_set(out: Path, profile: str, count: int, seed: int, start: int = 0, quality: int = 90,
               progress: bool = True, label_height: str = "ground") -> int:
    """Render frames ``start`` .. ``count - 1`` of the set into ``out``; returns the number written."""
    (out / "image").mkdir(parents=True, exist_ok=True)
    (out / "label").mkdir(parents=True, exist_ok=True)
    t0 = time.time()
    n = 0
    with open(out / "params.jsonl", "a") as f:
        for i in range(start, count):
            img, lab, rec = render_one(profile, seed, i, label_height=label_height)
            if rec["rows_labelled"] < 2:
                rec["skipped"] = "fewer than 2 labelled rows"
            else:
                cv2.imwrite(str(out / "image" / f"{i}.jpg"), img, [cv2.IMWRITE_JPEG_QUALITY, quality])
                cv2.imwrite(str(out / "label" / f"{i}.png"), lab)
                n += 1
            f.write(json.dumps(rec) + "\n")
            f.flush()
            if progress and (i + 1) % 50 == 0:
                print(f"edge-render-set: {i + 1}/{count} ({(time.time() - t0) / (i + 1 - start):.2f} s/frame)",
                      file=sys.stderr, flush=True)
    return n


def relabel_set(src: Path, out: Path, profile: str, seed: int, label_height: str, progress: bool = True) -> int:
    """New labels (``label_height``) for the frames of ``src``, a set rendered by ``render_set`` with this
    ``profile`` and ``seed``: ``out``/label/N.png, ``out``/params.jsonl, ``out``/image a link to ``src``/image
    (the images do not change; a frame ``src`` skipped stays skipped). Every frame's field and pose must match
    ``src``'s record (and, for ground labels, its labelled rows), else ValueError naming the frame: a wrong seed
    or profile is refused, not written. At canopy height a far row can leave the image or merge with its
    neighbour, so a frame may have a row fewer there."""
    src_recs = [json.loads(line) for line in (src / "params.jsonl").read_text().splitlines() if line.strip()]
    if not src_recs:
        raise ValueError(f"{src / 'params.jsonl'}: no frames")
    recs, labels = [], []
    for k, old in enumerate(src_recs):
        _, lab, rec = render_one(profile, seed, int(old["index"]), label_height=label_height, labels_only=True)
        if rec["field"] != old["field"] or rec["pose"] != old["pose"] or (
                label_height == "ground" and rec["rows_labelled"] != old["rows_labelled"]):
            raise ValueError(f"{src}: frame {old['index']} was not rendered with --profile {profile} --seed {seed}")
        recs.append({**rec, **({"skipped": old["skipped"]} if "skipped" in old else {})})
        labels.append(None if "skipped" in old else lab)
        if progress and (k + 1) % 200 == 0:
            print(f"edge-render-set: relabelled {k + 1}/{len(src_recs)}", file=sys.stderr, flush=True)
    (out / "label").mkdir(parents=True, exist_ok=True)
    if not (out / "image").exists():
        (out / "image").symlink_to((src / "image").resolve(), target_is_directory=True)
    for rec, lab in zip(recs, labels, strict=True):
        if lab is not None:
            cv2.imwrite(str(out / "label" / f"{rec['index']}.png"), lab)
    (out / "params.jsonl").write_text("".join(json.dumps(r) + "\n" for r in recs))
    return sum(lab is not None for lab in labels)


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(prog="edge-render-set", description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--out", type=Path, required=True, help="output folder (image/, label/, params.jsonl)")
    ap.add_argument("--profile", choices=PROFILES, default="dr")
    ap.add_argument("--count", type=int, default=1000)
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--start", type=int, default=0, help="first index (to continue or split a set)")
    ap.add_argument("--quality", type=int, default=90, help="JPEG quality")
    ap.add_argument("--label-height", choices=LABEL_HEIGHTS, default="ground",
                    help="rows labelled on the ground (default) or at the crop's mean leaf height (the visible row)")
    ap.add_argument("--labels-from", type=Path, metavar="SET",
                    help="only new labels (--label-height) for SET, a set rendered with this --profile and --seed: "
                         "OUT/image links to SET's images (--count and --start are not used)")
    a = ap.parse_args(argv)
    if a.labels_from is not None:
        try:
            n = relabel_set(a.labels_from, a.out, a.profile, a.seed, a.label_height)
        except FileNotFoundError as e:
            print(f"edge-render-set: {e.filename}: not found (--labels-from needs a rendered set)", file=sys.stderr)
            return 2
        except (RenderError, OSError, ValueError, KeyError) as e:
            print(f"edge-render-set: {e}", file=sys.stderr)
            return 2
        print(f"edge-render-set: wrote {n} {a.label_height} labels to {a.out} (images: {a.labels_from})")
        return 0
    if a.count <= 0 or a.start < 0:
        print("edge-render-set: --count must be positive and --start >= 0", file=sys.stderr)
        return 2
    try:
        n = render_set(a.out, a.profile, a.count, a.seed, a.start, a.quality, label_height=a.label_height)
    except (RenderError, OSError, ValueError) as e:
        print(f"edge-render-set: {e}", file=sys.stderr)
        return 2
    print(f"edge-render-set: wrote {n} frames to {a.out}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
