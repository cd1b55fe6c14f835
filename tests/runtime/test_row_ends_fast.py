"""The fast row-ends stage (issue 19) gives what the straightforward formulation gives, bit for bit.

Each reference below is the formulation the stage had before it was made faster (float plant map,
a walk on float mask slices, speck removal run by run); the fast code must agree exactly.
"""

from __future__ import annotations

import cv2
import numpy as np
import pytest

from edge.config import Config
from edge.row_ends import (
    _drop_specks,
    _follow,
    find_row_end,
    green_counts,
    green_map,
    mask_row_bits,
    plant_map,
)
from edge.tiling import plan_tiles, scale_frame


def _follow_reference(mask, yi, xs, threshold, band_px, max_shift_px=60.0):
    w = mask.shape[1]
    best = [0.0] * len(yi)
    xt = [float(x) for x in xs]
    off, rate, lim = 0.0, 0.0, float(max_shift_px)
    for i in range(len(yi)):
        x0 = xt[i]
        pred = min(max(off + rate, -lim), lim)
        c = int(round(x0 + pred))
        lo, hi = max(0, c - band_px), min(w, c + band_px + 1)
        xt[i] = x0 + pred
        if lo >= hi:
            rate *= 0.9
            continue
        seg = mask[int(yi[i]), lo:hi].tolist()
        best[i] = max(seg)
        if best[i] >= threshold:
            hit = [j for j, v in enumerate(seg) if v >= threshold]
            new = sum(hit) / len(hit) + lo - x0
            rate = 0.5 * rate + 0.5 * (new - off)
            off = min(max(new, -lim), lim)
            xt[i] = x0 + off
        else:
            off, rate = pred, rate * 0.9
    return np.asarray(best) >= threshold, np.asarray(xt)


def _drop_specks_reference(sup, dist, speck_m=0.08, clear_m=0.5):
    out = sup.copy()
    idx = np.nonzero(sup)[0]
    if len(idx) == 0:
        return out
    runs = np.split(idx, np.nonzero(np.diff(idx) > 1)[0] + 1)
    for j, run in enumerate(runs):
        a, b = dist[run[0]], dist[run[-1]]
        if b - a >= speck_m:
            continue
        prev_ok = j > 0 and a - dist[runs[j - 1][-1]] < clear_m
        next_ok = j + 1 < len(runs) and dist[runs[j + 1][0]] - b < clear_m
        if not (prev_ok or next_ok):
            out[run] = False
    return out


def test_green_map_is_the_plant_map_threshold_on_the_boundary_and_elsewhere():
    g, r = np.meshgrid(np.arange(256), np.arange(256), indexing="ij")
    boundary = []
    for b in range(256):  # every colour exactly on the threshold (19 G - 11 R - 11 B == 1) and next to it
        for d in (-1, 0, 1, 2):
            ok = 19 * g - 11 * r - 11 * b == 1 + d
            boundary.append(np.stack([np.full(ok.sum(), b), g[ok], r[ok]], axis=1))
    rng = np.random.default_rng(3)
    px = np.concatenate([*boundary, rng.integers(0, 256, (200_000, 3))]).astype(np.uint8)
    img = px[: len(px) // 500 * 500].reshape(-1, 500, 3)
    assert np.array_equal(green_map(img), plant_map(img, (img.shape[1], img.shape[0])) >= 0.5)


@pytest.mark.parametrize("seed", range(6))
def test_follow_on_packed_bits_matches_the_walk_on_float_slices(seed):
    rng = np.random.default_rng(seed)
    h, w = 96, 160
    mask = cv2.GaussianBlur(rng.random((h, w)).astype(np.float32), (0, 0), 2.0)
    mask = (mask - mask.min()) / (mask.max() - mask.min())
    yi = np.arange(h - 1, -1, -1)
    xs = np.clip(80 + 30 * np.sin(yi / 17.0 + seed) + rng.normal(0, 2, h), 0, w - 1)
    for thr in (0.4, 0.5, 0.6):
        for band in (1, 3):
            ref = _follow_reference(mask, yi, xs, thr, band, max_shift_px=20.0)
            fast = _follow(mask, yi, xs, thr, band, max_shift_px=20.0)
            with_bits = _follow(mask, yi, xs, thr, band, max_shift_px=20.0, row_bits=mask_row_bits(mask, thr))
            for got in (fast, with_bits):
                assert np.array_equal(got[0], ref[0]) and np.array_equal(got[1], ref[1])


@pytest.mark.parametrize("seed", range(20))
def test_drop_specks_matches_run_by_run(seed):
    rng = np.random.default_rng(seed)
    n = 200
    sup = rng.random(n) < rng.uniform(0.1, 0.9)
    dist = np.cumsum(rng.uniform(0.0, 0.06, n))
    assert np.array_equal(_drop_specks(sup, dist), _drop_specks_reference(sup, dist))


def test_find_row_end_takes_a_plant_map_a_green_map_or_counts_alike():
    from edge.camera import d435i_intrinsics
    from edge.rows import extract_rows
    from edge.types import CameraMount

    h, w = 144, 256
    yy, xx = np.mgrid[0:h, 0:w]
    mask = np.clip(1.0 - np.abs(xx - (128 + (yy - h) * 0.3)) / 6.0, 0, 1).astype(np.float32)
    bgr = np.full((h, w, 3), (90, 100, 110), np.uint8)
    bgr[(mask > 0.2) & (yy > 60)] = (40, 160, 60)     # plants only on the near part of the row
    rows = extract_rows(mask, Config().rows, threshold=0.4)
    assert rows
    intr, mount = d435i_intrinsics(w, h), CameraMount(height_m=0.6, pitch_deg=25.0)
    plants = plant_map(bgr, (w, h))
    outs = [find_row_end(mask, rows[0], (w, h), intr, mount, threshold=0.4, plants=p)
            for p in (plants, green_map(bgr), green_counts(plants), green_counts(green_map(bgr)))]
    assert outs[0] is not None and outs[0].end
    assert all(o == outs[0] for o in outs[1:])


def test_the_tile_stage_image_gives_the_same_green_as_resizing_the_frame():
    from edge.pipeline import Pipeline

    p = Pipeline(Config())
    rng = np.random.default_rng(0)
    for w, h in ((1280, 720), (640, 360), (848, 480)):
        bgr = cv2.GaussianBlur(rng.integers(0, 256, (h, w, 3), dtype=np.uint8), (0, 0), 1.5)
        ww, wh = p.work_size(w, h)
        scaled = scale_frame(bgr, plan_tiles(w, h, p.cfg.tiling.tile_size, p.cfg.tiling.min_overlap),
                             p.model.input_size)
        want = green_map(cv2.resize(bgr, (ww, wh), interpolation=cv2.INTER_AREA))
        assert np.array_equal(p.green(bgr, (wh, ww), scaled), want)
        assert np.array_equal(p.green(bgr, (wh, ww)), want)
