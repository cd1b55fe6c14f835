"""edge.rows: synthetic masks with known rows, bad input, property tests, real CRDLD labels."""

from __future__ import annotations

import math

import cv2
import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st
from sklearn.cluster import DBSCAN

from edge.config import RowsConfig
from edge.rows import MaskError, Row, binarize, dbscan_precomputed, extract_rows


def converging(xs_bottom, vp=(256, -200), size=(512, 512), thickness=8):
    """Mask of straight rows from (x, H-1) to a common vanishing point; returns (mask, angles_deg)."""
    h, w = size
    m = np.zeros((h, w), np.uint8)
    angles = []
    for xb in xs_bottom:
        cv2.line(m, (int(xb), h - 1), vp, 255, thickness, lineType=cv2.LINE_AA)
        angles.append(math.degrees(math.atan2(vp[0] - xb, (h - 1) - vp[1])))
    return m, angles


def test_converging_rows_angles_count_and_bottom():
    m, angles = converging([40, 150, 256, 360, 470])
    rows = extract_rows(m)
    assert len(rows) == 5
    for r, a, xb in zip(rows, angles, [40, 150, 256, 360, 470], strict=True):
        assert abs(r.angle_deg - a) < 0.5
        assert abs(r.x_bottom - xb) < 2.0
        assert not r.curved
        assert 0.9 <= r.confidence <= 1.0


def test_sign_convention_far_end_right_is_positive():
    m = np.zeros((256, 256), np.uint8)
    cv2.line(m, (60, 255), (160, 0), 255, 5)  # top end to the right of the bottom end
    (r,) = extract_rows(m)
    assert r.angle_deg == pytest.approx(math.degrees(math.atan2(100, 255)), abs=0.5)
    assert r.angle_deg > 0
    m = cv2.flip(m, 1)
    (r,) = extract_rows(m)
    assert r.angle_deg < 0


def test_parallel_rows_are_separated():
    """Top-down view: equal angles, rows only differ in position (angle-only DBSCAN would merge them)."""
    m = np.zeros((512, 512), np.uint8)
    for xb in [60, 160, 260, 360, 460]:
        cv2.line(m, (xb, 511), (xb + 60, 0), 255, 6)
    rows = extract_rows(m)
    assert len(rows) == 5
    want = math.degrees(math.atan2(60, 511))
    assert all(abs(r.angle_deg - want) < 0.5 for r in rows)
    assert [round(r.x_bottom / 100) for r in rows] == [1, 2, 3, 4, 5]


def _rows_key(rows):
    return [(round(r.x_bottom, 3), round(r.angle_deg, 3), r.curved) for r in rows]


@pytest.mark.crdld
def test_vanishing_point_helps_on_real_model_masks(crdld, default_model):
    """On the shipped model's masks of all 237 real val images (run as edge-eval does: 512x512 shown at
    16:9, tiles), the fan through the vanishing point scores a higher CRDA than the fitted rows alone,
    leaves the centre-row angle error no worse (within 0.01 deg) and misses the centre row on at most one
    more image. (croprow-unet-edge16ctx4-gd4 on an AVX-512 VNNI CPU: CRDA 0.746 vs 0.735, centre angle
    1.0290 vs 1.0287 deg, hits 235 vs 236 of 237; its INT8 kernels give slightly other masks on AVX2-only
    CPUs. The earlier croprow-unet-edge16ctx4, rows above 0.8 x its threshold: CRDA 0.752 vs 0.740, centre
    angle 0.99 vs 1.07 deg, hit 0.987 vs 0.992; croprow-unet-edge16ctx at the old row settings: 0.736 vs
    0.729; the model without context layers gained more: 0.703 vs 0.682, hit 0.979 vs 0.954.)"""
    from edge.config import Config
    from edge.pipeline import Pipeline
    from export.data import list_labelled
    from lab.metrics import gt_rows_from_label, row_scores

    cfg = Config()
    cfg.model.path = default_model
    pipe = Pipeline(cfg)
    scores = {True: [], False: []}
    for img_path, lab_path in list_labelled(crdld / "val"):
        bgr = cv2.resize(cv2.imread(str(img_path)), (512, 512), interpolation=cv2.INTER_AREA)
        mask = pipe.mask(cv2.resize(bgr, (910, 512), interpolation=cv2.INTER_LINEAR))
        lab = cv2.imread(str(lab_path), cv2.IMREAD_GRAYSCALE)
        gt = gt_rows_from_label((cv2.resize(lab, (512, 512), interpolation=cv2.INTER_LINEAR) > 127).astype(np.uint8))
        for vp in (True, False):
            rows = extract_rows(mask, RowsConfig(vanishing_point=vp), threshold=pipe.rows_threshold)
            rows = [r.scaled(512 / mask.shape[1], 512 / mask.shape[0]) for r in rows]
            scores[vp].append(row_scores(rows, gt, 512, 512))
    crda = {k: np.mean([s.crda for s in v if s.crda is not None]) for k, v in scores.items()}
    angle = {k: np.mean([s.centre_angle_err_deg for s in v if s.centre_angle_err_deg is not None]) for k, v in scores.items()}
    hits = {k: sum(bool(s.centre_hit) for s in v) for k, v in scores.items()}
    assert crda[True] > crda[False] + 0.003, crda
    assert angle[True] < angle[False] + 0.01, angle
    assert hits[True] >= hits[False] - 1, hits


def test_vanishing_point_left_alone_for_parallel_and_curved_rows():
    """Top-down views (parallel rows) and curved rows have no common vanishing point: the fan is not used."""
    par = np.zeros((512, 512), np.uint8)
    for xb in [60, 160, 260, 360, 460]:
        cv2.line(par, (xb, 511), (xb + 60, 0), 255, 6)
    cur = np.zeros((512, 512), np.uint8)
    y = np.arange(512, dtype=np.float64)
    for xb in [80, 200, 320, 440]:
        x = xb + 0.0003 * (511 - y) ** 2 - 0.15 * (511 - y)
        cv2.polylines(cur, [np.stack([x, y], 1).round().astype(np.int32)], False, 255, 7)
    off = RowsConfig(vanishing_point=False)
    for m in (par, cur):
        assert _rows_key(extract_rows(m)) == _rows_key(extract_rows(m, off))


def test_vanishing_point_rows_match_converging_truth_at_frame_size():
    """With the fan on, rows of a clean converging mask stay within 1 px and 0.3 degrees of the truth."""
    m, angles = converging([40, 150, 256, 360, 470])
    for cfg in (RowsConfig(), RowsConfig(vanishing_point=False)):
        rows = extract_rows(m, cfg)
        assert len(rows) == 5
        for r, a, xb in zip(rows, angles, [40, 150, 256, 360, 470], strict=True):
            assert abs(r.angle_deg - a) < 0.3 and abs(r.x_bottom - xb) < 1.0


def test_rows_span_to_the_border_across_gaps():
    """A row broken by plant gaps is one row drawn from the image bottom to the top border."""
    m = np.zeros((512, 512), np.uint8)
    cv2.line(m, (250, 511), (270, 0), 255, 8)
    m[100:180] = 0
    m[300:330] = 0
    m[480:] = 0
    (r,) = extract_rows(m)
    ys = r.points[:, 1]
    assert ys[0] == pytest.approx(511, abs=1.0) and ys[-1] == pytest.approx(0, abs=1.0)
    assert np.all(np.diff(ys) < 0)  # near -> far
    assert r.x_bottom == pytest.approx(250, abs=1.5)
    assert 0.5 < r.confidence < 0.95


def test_row_leaving_through_the_side_border():
    m = np.zeros((512, 512), np.uint8)
    cv2.line(m, (0, 300), (300, 0), 255, 7)
    (r,) = extract_rows(m)
    assert r.angle_deg == pytest.approx(45.0, abs=0.5)
    near = r.points[0]
    assert near[0] == pytest.approx(0.0, abs=1.0) and near[1] == pytest.approx(300, abs=2.0)
    assert r.x_bottom == pytest.approx(-211, abs=3.0)  # extrapolated to y = H - 1
    assert float(r.x_at(150.0)) == pytest.approx(150, abs=2.0)


def test_curved_rows_get_curved_polylines():
    h = w = 512
    m = np.zeros((h, w), np.uint8)
    truth = []
    for xb in [80, 200, 320, 440]:
        y = np.arange(h, dtype=np.float64)
        x = xb + 0.0003 * (h - 1 - y) ** 2 - 0.15 * (h - 1 - y)
        cv2.polylines(m, [np.stack([x, y], 1).round().astype(np.int32)], False, 255, 7)
        truth.append((x, y))
    rows = extract_rows(m)
    assert len(rows) == 4
    for r, (x, y) in zip(rows, truth, strict=True):
        assert r.curved
        inside = (x >= 0) & (x <= w - 1)
        assert np.max(np.abs(r.x_at(y[inside]) - x[inside])) < 2.0
    # the same mask with curves disabled gives straight rows that fit worse
    straight = extract_rows(m, RowsConfig(allow_curves=False))
    assert len(straight) == 4 and not any(r.curved for r in straight)


def test_straight_rows_are_not_called_curved():
    m, _ = converging([100, 256, 412], thickness=12)
    assert not any(r.curved for r in extract_rows(m))


def test_input_kinds_agree_and_scale():
    m, _ = converging([40, 150, 256, 360, 470])
    ref = extract_rows(m)
    for variant in (m > 127, (m > 127).astype(np.uint8), m.astype(np.float32) / 255.0, m[:, :, None]):
        rows = extract_rows(variant)
        assert len(rows) == len(ref)
        assert all(abs(a.angle_deg - b.angle_deg) < 0.3 for a, b in zip(rows, ref, strict=True))
    # a 16:9 frame-sized mask: rows come back in its own pixel frame
    big = cv2.resize(m, (1280, 720), interpolation=cv2.INTER_NEAREST)
    rows = extract_rows(big)
    assert len(rows) == 5
    scaled = [r.scaled(1280 / 512, 720 / 512) for r in ref]
    for a, b in zip(rows, scaled, strict=True):
        assert abs(a.x_bottom - b.x_bottom) < 4.0
        assert abs(a.angle_deg - b.angle_deg) < 0.5


def test_threshold_on_probabilities():
    m, _ = converging([100, 256, 412])
    p = m.astype(np.float32) / 255.0 * 0.6  # peak probability 0.6
    assert len(extract_rows(p, threshold=0.5)) == 3
    assert extract_rows(p, threshold=0.7) == []


def test_row_methods():
    r = Row(points=np.array([[10, 99], [30, 0]], np.float32), angle_deg=math.degrees(math.atan2(20, 99)),
            x_bottom=10.0, confidence=1.0, curved=False)
    assert float(r.x_at(49.5)) == pytest.approx(20.0)
    assert float(r.x_at(-99.0)) == pytest.approx(50.0)  # extrapolated
    s = r.scaled(2.0, 1.0)
    assert float(s.x_at(99.0)) == pytest.approx(20.5)
    assert s.angle_deg == pytest.approx(math.degrees(math.atan2(40, 99)), abs=1e-6)


@pytest.mark.parametrize("mask", [
    np.zeros((256, 256), np.uint8),
    np.full((256, 256), 255, np.uint8),
    np.ones((1, 1), np.uint8),
    np.ones((1, 300), np.float32),
    np.zeros((5, 5), bool),
])
def test_featureless_masks_give_no_rows(mask):
    assert extract_rows(mask) == []


def test_one_pixel_and_noise_give_no_rows():
    m = np.zeros((256, 256), np.uint8)
    m[128, 128] = 255
    assert extract_rows(m) == []
    rng = np.random.default_rng(1)
    noise = (rng.random((256, 256)) > 0.995).astype(np.uint8) * 255
    assert extract_rows(noise) == []


@pytest.mark.parametrize(("mask", "words"), [
    (np.zeros((64, 64), np.int32), "dtype"),
    (np.zeros((64, 64), np.uint16), "dtype"),
    (np.zeros((64, 64, 3), np.uint8), "2-D"),
    (np.zeros((64,), np.uint8), "2-D"),
    (np.zeros((0, 64), np.uint8), "empty"),
    (np.full((64, 64), 255.0, np.float32), "probabilities"),
    (np.full((64, 64), np.nan, np.float32), "NaN"),
    ([[0, 1], [1, 0]], "numpy array"),
])
def test_bad_masks_raise_mask_error(mask, words):
    with pytest.raises(MaskError, match=words):
        extract_rows(mask)


def test_bad_threshold():
    with pytest.raises(MaskError, match="threshold"):
        binarize(np.zeros((8, 8), np.float32), threshold=1.5)


@settings(max_examples=40, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(st.lists(st.floats(-1.0, 1.0), min_size=2, max_size=40), st.floats(0.05, 2.0),
       st.integers(1, 4))
def test_dbscan_matches_sklearn(values, eps, min_samples):
    x = np.array(values)[:, None]
    d = np.abs(x - x.T)
    ours = dbscan_precomputed(d, eps, min_samples)
    ref = DBSCAN(eps=eps, min_samples=min_samples, metric="precomputed").fit(d).labels_
    # same partition (labels may be numbered differently; core points decide it)
    assert np.array_equal(ours == -1, ref == -1)
    for lab in np.unique(ref[ref >= 0]):
        assert np.unique(ours[ref == lab]).size == 1


@settings(max_examples=30, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(n=st.integers(1, 6), spread=st.floats(0.55, 0.9), vp_x=st.floats(0.3, 0.7),
       vp_y=st.floats(-1.5, -0.3), thickness=st.integers(4, 10), parallel=st.booleans(),
       tilt=st.floats(-0.15, 0.15))
def test_random_line_sets(n, spread, vp_x, vp_y, thickness, parallel, tilt):
    """Random row sets (converging or parallel, >= 1/10 of the width apart at the bottom): every row found, angles
    within 0.5 degree."""
    h = w = 512
    lo, hi = (0.5 - spread / 2) * w, (0.5 + spread / 2) * w
    xs = np.linspace(lo, hi, n) if n > 1 else np.array([w * vp_x])
    m = np.zeros((h, w), np.uint8)
    want = []
    for xb in xs:
        if parallel:
            top = (xb + tilt * h, 0.0)
        else:
            vx, vy = vp_x * w, vp_y * h
            t = (h - 1) / ((h - 1) - vy)
            top = (xb + (vx - xb) * t, 0.0)
        cv2.line(m, (int(round(xb)), h - 1), (int(round(top[0])), 0), 255, thickness)
        want.append(math.degrees(math.atan2(round(top[0]) - round(xb), h - 1)))
    rows = extract_rows(m)
    assert len(rows) == n
    got = sorted(r.angle_deg for r in rows)
    assert np.allclose(got, sorted(want), atol=0.5)


@settings(max_examples=40, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(h=st.integers(1, 300), w=st.integers(1, 300), kind=st.sampled_from(["noise", "lines", "prob", "dots"]),
       seed=st.integers(0, 2**16))
def test_any_valid_mask_gives_sane_rows(h, w, kind, seed):
    """Whatever a valid mask holds, extraction returns finite rows (or none), never an exception."""
    rng = np.random.default_rng(seed)
    if kind == "noise":
        m = (rng.random((h, w)) > rng.random()).astype(np.uint8) * 255
    elif kind == "prob":
        m = rng.random((h, w)).astype(np.float32)
    elif kind == "lines":
        m = np.zeros((h, w), np.uint8)
        for _ in range(int(rng.integers(1, 8))):
            p0 = (int(rng.integers(-50, w + 50)), int(rng.integers(-50, h + 50)))
            p1 = (int(rng.integers(-50, w + 50)), int(rng.integers(-50, h + 50)))
            cv2.line(m, p0, p1, 255, int(rng.integers(1, 15)))
    else:
        m = np.zeros((h, w), bool)
        m[rng.integers(0, h, size=20), rng.integers(0, w, size=20)] = True
    rows = extract_rows(m)
    assert [r.x_bottom for r in rows] == sorted(r.x_bottom for r in rows)
    for r in rows:
        assert r.points.shape[0] >= 2 and np.isfinite(r.points).all()
        assert np.all(r.points[:, 0] >= 0) and np.all(r.points[:, 0] <= w - 1)
        assert np.all(np.diff(r.points[:, 1]) <= 1e-3)  # near -> far
        assert math.isfinite(r.angle_deg) and abs(r.angle_deg) <= 90 and math.isfinite(r.x_bottom)
        assert 0.0 <= r.confidence <= 1.0


@pytest.mark.crdld
def test_real_labels_give_plausible_rows(crdld):
    files = sorted((crdld / "val" / "label").glob("*.jpg"))[:40]
    assert files
    counts = []
    for f in files:
        lab = cv2.imread(str(f), cv2.IMREAD_GRAYSCALE)
        rows = extract_rows(lab)
        counts.append(len(rows))
        for r in rows:
            assert -80 <= r.angle_deg <= 80
            assert r.points[0, 1] >= r.points[-1, 1]
            assert np.all((r.points >= -0.01) & (r.points <= 255.01))
    counts = np.array(counts)
    assert counts.min() >= 2 and counts.max() <= 13
    assert 4 <= np.median(counts) <= 9


@pytest.mark.crdld
def test_real_label_rows_cover_the_label(crdld):
    """Rows from a label, drawn back, lie on the label and cover it (the label shows the rows)."""
    from skimage.morphology import skeletonize

    for name in ("10.jpg", "100.jpg", "137.jpg", "203.jpg"):
        lab = cv2.imread(str(crdld / "val" / "label" / name), cv2.IMREAD_GRAYSCALE)
        on = lab > 127
        rows = extract_rows(lab, RowsConfig(min_length_frac=0.1, min_support=0.1))
        drawn = np.zeros_like(lab)
        for r in rows:
            cv2.polylines(drawn, [np.round(r.points).astype(np.int32)], False, 255, 1)
        near_rows = cv2.distanceTransform((drawn == 0).astype(np.uint8), cv2.DIST_L2, 3)
        near_label = cv2.distanceTransform((~on).astype(np.uint8), cv2.DIST_L2, 3)
        assert np.mean(near_rows[skeletonize(on)] <= 3) > 0.95, name
        assert np.mean(near_label[drawn > 0] <= 3) > 0.85, name


def test_bench_entry_point_runs(capsys):
    """The benchmark CLI works (the figure itself is reported, not asserted: the machine is shared)."""
    from edge.rows.__main__ import main

    assert main(["--bench", "--n", "3"]) == 0
    out = capsys.readouterr().out
    assert "median" in out and "p95" in out


# ----------------------------------------------------------------------------------------------------
# fragmented, thick, probabilistic masks (what a U-Net outputs: blobs on the plants, gaps between them)


def blob_row(m, p0, p1, rng, n_blobs=9, fill=0.55, width=(14, 26), peak=(0.7, 1.0)):
    """Draw a row from p0 to p1 as a dashed chain of thick elliptic probability blobs covering about
    ``fill`` of its length (random sizes, jitter across the row and peak values)."""
    (x0, y0), (x1, y1) = p0, p1
    length = math.hypot(x1 - x0, y1 - y0)
    ang = math.degrees(math.atan2(y1 - y0, x1 - x0))
    step = 1.0 / n_blobs
    for k in range(n_blobs):
        t = (k + 0.5 + rng.uniform(-0.2, 0.2)) * step
        cx, cy = x0 + t * (x1 - x0), y0 + t * (y1 - y0)
        nx, ny = -(y1 - y0) / length, (x1 - x0) / length
        j = rng.uniform(-2.0, 2.0)
        half_len = 0.5 * fill * step * length * rng.uniform(0.7, 1.3)
        half_w = 0.5 * rng.uniform(*width)
        blob = np.zeros_like(m)
        cv2.ellipse(blob, (int(round(cx + j * nx)), int(round(cy + j * ny))),
                    (int(round(half_len)), int(round(half_w))), ang, 0, 360, float(rng.uniform(*peak)), -1)
        np.maximum(m, cv2.GaussianBlur(blob, (0, 0), 3.0), out=m)


def test_dashed_thick_blob_row_is_one_row_across_the_image():
    """A row drawn as dashes of thick, soft blobs comes back as ONE row spanning the image, within 1 degree."""
    rng = np.random.default_rng(3)
    h = w = 512
    m = np.zeros((h, w), np.float32)
    p0, p1 = (200.0, 511.0), (300.0, 0.0)
    blob_row(m, p0, p1, rng)
    rows = extract_rows(m, threshold=0.4)
    assert len(rows) == 1
    (r,) = rows
    want = math.degrees(math.atan2(p1[0] - p0[0], p0[1] - p1[1]))
    assert abs(r.angle_deg - want) < 1.0
    assert r.x_bottom == pytest.approx(200.0, abs=4.0)
    ys = r.points[:, 1]
    assert ys[0] == pytest.approx(h - 1, abs=1.0) and ys[-1] == pytest.approx(0.0, abs=1.0)  # border to border
    assert float(r.x_at(255.5)) == pytest.approx(250.0, abs=3.0)
    assert not r.curved


def test_fragmented_probabilistic_rows_converging():
    """Five converging rows of soft blobs plus weak clutter (model-like masks at the 16:9 working size),
    ten random fields: every row found once (no extra rows) in at least 9 of 10, angles within 1.5
    degrees for 90 % of the rows and x at the bottom within 5 px for 90 % (blobs of neighbouring rows
    merge near the vanishing point, where a row's fit may be pulled a little)."""
    right, ang_err, x_err = 0, [], []
    for seed in range(10):
        rng = np.random.default_rng(seed)
        h, w = 256, 455
        m = np.zeros((h, w), np.float32)
        vp = (w / 2 + rng.uniform(-40, 40), -30.0)
        xs = np.linspace(30, w - 30, 5) + rng.uniform(-10, 10, 5)
        want = []
        for xb in xs:
            blob_row(m, (xb, h - 1.0), vp, rng, n_blobs=7, width=(8, 14))
            want.append(math.degrees(math.atan2(vp[0] - xb, (h - 1) - vp[1])))
        for _ in range(12):  # scattered weak specks (weeds, soil)
            c = (int(rng.integers(0, w)), int(rng.integers(0, h)))
            cv2.circle(m, c, int(rng.integers(2, 5)), float(rng.uniform(0.2, 0.6)), -1)
        m = np.clip(m + rng.normal(0, 0.03, m.shape).astype(np.float32), 0, 1)
        rows = extract_rows(m, threshold=0.4)
        if len(rows) != 5:
            continue
        right += 1
        ang_err += [abs(r.angle_deg - a) for r, a in zip(rows, want, strict=True)]
        x_err += [abs(r.x_bottom - xb) for r, xb in zip(rows, xs, strict=True)]
    assert right >= 9
    assert np.percentile(ang_err, 90) < 1.5 and np.percentile(x_err, 90) < 5.0


def test_thick_lines_give_one_row_each():
    """Rows 30 px thick (a blurry model at 512 px): one row per line, on its centre line."""
    m, angles = converging([60, 256, 452], vp=(256, -300), thickness=30)
    rows = extract_rows(m)
    assert len(rows) == 3
    for r, a, xb in zip(rows, angles, [60, 256, 452], strict=True):
        assert abs(r.angle_deg - a) < 1.0
        assert abs(r.x_bottom - xb) < 3.0


def test_hysteresis_keeps_faint_flanks_of_a_row_but_not_faint_specks():
    """Probabilities between low_threshold_ratio x threshold and the threshold count only where they touch
    a confident pixel: a row whose blobs are confident only at their cores is found whole; a faint chain
    that nowhere reaches the threshold is no row."""
    h = w = 256
    m = np.zeros((h, w), np.float32)
    cv2.line(m, (80, 255), (100, 0), 0.3, 9)          # faint body of a row ...
    for y in range(10, 256, 40):                      # ... confident at a few cores
        cv2.circle(m, (int(round(80 + 20 * (255 - y) / 255)), y), 4, 0.9, -1)
    cv2.line(m, (190, 255), (170, 0), 0.3, 9)         # a faint chain and nothing else
    rows = extract_rows(m, threshold=0.4)
    assert len(rows) == 1
    assert rows[0].x_bottom == pytest.approx(80.0, abs=2.5)
    assert rows[0].confidence > 0.8                   # the faint flanks count as support
    assert extract_rows(m, RowsConfig(low_threshold_ratio=1.0), threshold=0.4)[0].confidence < 0.5


def test_directed_hough_votes_only_along_each_points_direction():
    """A centre point votes only for lines near its own direction: points on the line x = 100 whose
    local direction runs along it give that line; the same points with a direction across it (blobs of
    rows that a line merely crosses) give no line near it."""
    from edge.rows.hough import _hough_directed

    y = np.arange(0.0, 256.0)
    x = np.full_like(y, 100.0)
    lines = _hough_directed(x, y, np.zeros_like(y), 30, 10, 80.0, 10.0)
    rho, theta = lines[0]
    assert abs(rho - 100.0) <= 1.0 and min(theta, math.pi - theta) < math.radians(1.0)
    across = _hough_directed(x, y, np.full_like(y, 1.0), 30, 10, 80.0, 10.0)  # 45 degrees off
    phi = np.degrees(np.where(across[:, 1] < np.pi / 2, across[:, 1], across[:, 1] - np.pi)) if len(across) else []
    assert all(abs(p) > 30 for p in phi)
    assert _hough_directed(x, y, np.full_like(y, np.nan), 30, 10, 80.0, 10.0).shape == (0, 2)


@pytest.mark.parametrize("over", [{"centres": "skeleton"}, {"clustering": "dbscan"}])
def test_paper_variants_still_work_on_clean_masks(over):
    """The paper's skeleton centre lines and DBSCAN clustering remain available and find clean rows."""
    m, angles = converging([40, 150, 256, 360, 470])
    rows = extract_rows(m, RowsConfig(**over))
    assert len(rows) == 5
    for r, a in zip(rows, angles, strict=True):
        assert abs(r.angle_deg - a) < 0.7


def test_leader_clustering_does_not_chain():
    """Single-linkage DBSCAN chains a-b-c although a and c are far apart; leaders keep c separate."""
    from edge.rows.clustering import _leaders

    d = np.array([[0.0, 0.9, 1.8], [0.9, 0.0, 0.9], [1.8, 0.9, 0.0]])
    assert np.unique(dbscan_precomputed(d, 1.0)).size == 1
    assert _leaders(d, 1.0).tolist() == [0, 2]


def test_probability_mask_is_not_modified():
    m, _ = converging([100, 256, 412])
    p = (m.astype(np.float32) / 255.0) * 0.8
    before = p.copy()
    extract_rows(p, threshold=0.4)
    assert np.array_equal(p, before)
