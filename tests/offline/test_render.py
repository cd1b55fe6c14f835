"""Field renderer: determinism, ground truth that matches the pixels and the signs, fixtures."""

from __future__ import annotations

import json
import math
from pathlib import Path

import cv2
import numpy as np
import pytest

from edge.camera import d435i_intrinsics, row_to_ground_line
from lab.render import (
    CRDLD_MOUNT,
    Field,
    FieldParams,
    FieldRenderer,
    Pose,
    RenderError,
    hash_uniform,
    main,
    row_mask,
)

FIXTURES = Path(__file__).resolve().parents[2] / "fixtures"
SMALL = d435i_intrinsics(640, 360)
CLEAN = FieldParams(missing_prob=0.0, gap_prob=0.0, weeds_per_m2=0.0)


@pytest.fixture(scope="module")
def clean() -> FieldRenderer:
    return FieldRenderer(Field(CLEAN, seed=3), SMALL, CRDLD_MOUNT)


def _exg(bgr: np.ndarray) -> np.ndarray:
    b, g, r = (bgr[..., i].astype(np.int32) for i in range(3))
    return 2 * g - r - b


def test_hash_is_deterministic_and_uniform():
    a = hash_uniform(7, 1, np.arange(20000), 5, 2)
    np.testing.assert_array_equal(a, hash_uniform(7, 1, np.arange(20000), 5, 2))
    assert not np.array_equal(a, hash_uniform(8, 1, np.arange(20000), 5, 2))
    assert a.min() >= 0 and a.max() < 1
    assert abs(a.mean() - 0.5) < 0.01
    assert np.histogram(a, 10, (0, 1))[0].min() > 1800


def test_render_is_deterministic_by_seed(clean):
    pose = Pose(2.0, 0.05, 0.03)
    a = clean.render(pose, frame=1).bgr
    b = FieldRenderer(Field(CLEAN, seed=3), SMALL, CRDLD_MOUNT).render(pose, frame=1).bgr
    np.testing.assert_array_equal(a, b)
    assert a.shape == (360, 640, 3) and a.dtype == np.uint8
    other = FieldRenderer(Field(CLEAN, seed=4), SMALL, CRDLD_MOUNT).render(pose, frame=1).bgr
    assert np.abs(a.astype(int) - other).mean() > 5
    # only the sensor noise depends on the frame number
    c = clean.render(pose, frame=2).bgr
    assert 0 < np.abs(a.astype(int) - c).mean() < 4


def test_truth_polylines_lie_on_plants(clean):
    r = clean.render(Pose(1.0, -0.08, math.radians(5)))
    exg = _exg(r.bgr)
    assert len(r.truth.rows) >= 4
    h = SMALL.height
    on, off = [], []
    for row in r.truth.rows:
        pts = row.points
        if pts[0, 1] < h * 0.6:      # rows that enter from the side: check the ones from the bottom
            continue
        ys = np.arange(int(h * 0.5), h - 2)
        xs = np.interp(ys, pts[::-1, 1], pts[::-1, 0])
        inside = (xs > 3) & (xs < SMALL.width - 4)
        ys, xs = ys[inside], np.round(xs[inside]).astype(int)
        near = np.max([exg[ys, np.clip(xs + d, 0, SMALL.width - 1)] for d in (-2, -1, 0, 1, 2)], axis=0)
        on.append((near > 20).mean())
    # mid-lane lines between the rows: plant-free soil
    for a, b in zip(r.truth.rows[:-1], r.truth.rows[1:], strict=True):
        ys = np.arange(int(h * 0.6), h - 2)
        xa = np.interp(ys, a.points[::-1, 1], a.points[::-1, 0], left=np.nan, right=np.nan)
        xb = np.interp(ys, b.points[::-1, 1], b.points[::-1, 0], left=np.nan, right=np.nan)
        xm = (xa + xb) / 2
        ok = np.isfinite(xm) & (xm > 3) & (xm < SMALL.width - 4)
        if ok.sum() > 20:
            off.append((exg[ys[ok], np.round(xm[ok]).astype(int)] > 20).mean())
    assert len(on) >= 2 and len(off) >= 1
    assert min(on) > 0.35, on
    assert max(off) < 0.05, off


def test_truth_signs_straight(clean):
    # robot 0.1 m right of row 0 and turned 8 deg clockwise: the row is to its left and CCW of its heading
    r = clean.truth(Pose(3.0, -0.1, math.radians(-8)))
    assert r.followed_row == 0
    assert r.lateral_offset_m == pytest.approx(0.1)
    assert r.heading_deg == pytest.approx(8.0)
    # pure heading error: a row through the robot, CCW of its heading, leans LEFT (far end left)
    row = clean.truth(Pose(3.0, 0.0, math.radians(-8))).followed
    assert row.angle_deg < 0 and row.points[-1, 0] < row.points[0, 0]
    assert row.points[0, 1] == pytest.approx(SMALL.height - 1, abs=1e-3)   # starts at the bottom edge
    assert np.all(np.diff(row.points[:, 1]) <= 1e-6)                        # near -> far
    assert clean.truth(Pose(3.0, 0.0, math.radians(8))).followed.angle_deg > 0
    # pure offset: a row to the left starts left of centre and leans right, towards the vanishing point
    r2 = clean.truth(Pose(3.0, -0.12, 0.0))
    assert r2.lateral_offset_m == pytest.approx(0.12) and r2.heading_deg == pytest.approx(0.0)
    assert r2.followed.x_bottom < SMALL.cx and r2.followed.angle_deg > 0
    r3 = clean.truth(Pose(3.0, 0.12, math.radians(6)))
    assert r3.lateral_offset_m == pytest.approx(-0.12)
    assert r3.heading_deg == pytest.approx(-6.0)
    assert r3.followed.x_bottom > SMALL.cx
    # nearest row switches past half the spacing
    assert clean.truth(Pose(3.0, 0.3, 0.0)).followed_row == 1
    # driving the other way down the rows: still the nearest row, signs in the robot's frame
    r4 = clean.truth(Pose(3.0, 0.1, math.pi))
    assert r4.followed_row == 0 and r4.lateral_offset_m == pytest.approx(0.1)
    assert r4.heading_deg == pytest.approx(0.0, abs=1e-9)


def test_truth_agrees_with_camera_ground_fit(clean):
    pose = Pose(2.0, -0.07, math.radians(-6))
    t = clean.truth(pose)
    g = row_to_ground_line(t.followed.points, SMALL, CRDLD_MOUNT)
    assert math.degrees(g.heading_rad) == pytest.approx(t.heading_deg, abs=0.05)
    assert g.lateral_offset_m == pytest.approx(t.lateral_offset_m, abs=2e-3)
    for row in t.rows:
        assert row.lateral_offset_m == pytest.approx(
            row_to_ground_line(row.points, SMALL, CRDLD_MOUNT).lateral_offset_m, abs=5e-3)


def test_curved_rows_bend_the_right_way():
    for radius, sign in ((15.0, -1), (-15.0, 1)):
        rend = FieldRenderer(Field(FieldParams(radius_m=radius), seed=1), SMALL, CRDLD_MOUNT)
        t = rend.truth(Pose(0.0, 0.0, 0.0))
        assert t.heading_deg == pytest.approx(0.0, abs=1e-9)
        pts = t.followed.points
        # starts straight up from the centre, then bends left (R > 0) or right (R < 0)
        assert pts[0, 0] == pytest.approx(SMALL.cx, abs=10.0)
        assert sign * (pts[-1, 0] - pts[0, 0]) > 20
        # a quarter of the way round, the row has turned by 90 deg * quarter
        s = abs(radius) * math.pi / 8
        f = rend.field
        x, y = f.from_field(np.array([s]), np.array([0.0]))
        t2 = rend.truth(Pose(float(x[0]), float(y[0]), 0.0))
        assert t2.heading_deg == pytest.approx(math.copysign(22.5, radius), abs=1e-6)
        assert t2.lateral_offset_m == pytest.approx(0.0, abs=1e-9)


def test_field_contents_depend_on_position_not_pose():
    f = Field(FieldParams(), seed=5)
    a = f.plants(-1, 1, 0.0, 4.0)
    b = f.plants(-3, 2, -1.0, 6.0)
    key_b = dict(zip(b["key"].tolist(), zip(b["x"].tolist(), b["y"].tolist(), strict=True), strict=True))
    for k, x, y in zip(a["key"].tolist(), a["x"].tolist(), a["y"].tolist(), strict=True):
        assert key_b[k] == (x, y)
    spacing = np.diff(np.sort(a["x"][np.round(a["y"] / 0.5) == 0]))
    assert 0.1 < np.median(spacing) < 0.26


def test_gaps_and_weeds_follow_parameters():
    dense = Field(FieldParams(missing_prob=0.0, gap_prob=0.0), seed=2).plants(0, 0, 0.0, 60.0)
    gappy = Field(FieldParams(missing_prob=0.3, gap_prob=0.0), seed=2).plants(0, 0, 0.0, 60.0)
    assert len(gappy["x"]) == pytest.approx(0.7 * len(dense["x"]), rel=0.15)
    w = Field(FieldParams(weeds_per_m2=4.0), seed=2).weeds(0.0, 10.0, -2.0, 3.0)
    assert len(w["x"]) == pytest.approx(4.0 * 50, rel=0.3)
    assert len(Field(FieldParams(weeds_per_m2=0.0), seed=2).weeds(0.0, 10.0, -2.0, 3.0)["x"]) == 0


def test_row_mask_covers_polylines(clean):
    t = clean.truth(Pose(1.0, 0.0, 0.0))
    m = row_mask(t)
    assert m.shape == (SMALL.height, SMALL.width) and set(np.unique(m)) <= {0, 255}
    pts = np.round(t.followed.points).astype(int)
    assert (m[pts[:, 1], pts[:, 0]] == 255).all()
    assert 0.01 < (m > 0).mean() < 0.2


def test_bad_input_is_reported(tmp_path):
    with pytest.raises(RenderError, match="radius_m"):
        Field(FieldParams(radius_m=0.8))
    with pytest.raises(RenderError, match="pose"):
        FieldRenderer(Field(CLEAN), SMALL).render(Pose(float("nan"), 0.0, 0.0))
    assert main(["--out", str(tmp_path), "--frames", "0"]) == 2
    (tmp_path / "file").write_text("")
    assert main(["--out", str(tmp_path / "file" / "fx"), "--frames", "1", "--width", "64", "--height", "36"]) == 2


def test_generator_writes_consistent_fixtures(tmp_path):
    assert main(["--out", str(tmp_path / "a"), "--frames", "2", "--seed", "1", "--width", "320", "--height", "180"]) == 0
    gt = json.loads((tmp_path / "a" / "ground_truth.json").read_text())
    _check_fixtures(tmp_path / "a", gt)
    assert main(["--out", str(tmp_path / "b"), "--frames", "2", "--seed", "1", "--width", "320", "--height", "180"]) == 0
    gt_b = json.loads((tmp_path / "b" / "ground_truth.json").read_text())
    gt.pop("render_ms_mean"), gt_b.pop("render_ms_mean")
    assert json.dumps(gt["frames"]) == json.dumps(gt_b["frames"])
    for e in gt["frames"]:
        a = cv2.imread(str(tmp_path / "a" / e["file"]))
        b = cv2.imread(str(tmp_path / "b" / e["file"]))
        np.testing.assert_array_equal(a, b)


def _check_fixtures(root, gt):
    assert gt["format"] == "croprow-fixtures/1"
    w, h = gt["image_size"]
    intr = gt["intrinsics"]
    assert (intr["width"], intr["height"]) == (w, h)
    assert set(gt["mount"]) == {"height_m", "pitch_deg"}
    files = sorted(p.name for p in (root / "frames").glob("*.jpg"))
    assert files == sorted(e["file"].split("/")[-1] for e in gt["frames"])
    for e in gt["frames"]:
        img = cv2.imread(str(root / e["file"]))
        assert img is not None and img.shape == (h, w, 3), e["file"]
        FieldParams.model_validate(e["field"])
        assert {"x", "y", "yaw"} <= set(e["pose"])
        assert abs(e["heading_deg"]) < 45 and abs(e["lateral_offset_m"]) <= e["field"]["row_spacing_m"] / 2
        idx = [r["index"] for r in e["rows"]]
        assert e["followed_row"] in idx, e["file"]
        xb = [r["x_bottom"] for r in e["rows"]]
        assert xb == sorted(xb)
        for r in e["rows"]:
            p = np.array(r["points"])
            assert p.ndim == 2 and p.shape[1] == 2 and len(p) >= 2
            assert (p[:, 0] >= -0.01).all() and (p[:, 0] <= w - 1 + 0.01).all()
            assert (p[:, 1] >= -0.01).all() and (p[:, 1] <= h - 1 + 0.01).all()
            assert (np.diff(p[:, 1]) <= 1e-6).all()
        f = next(r for r in e["rows"] if r["index"] == e["followed_row"])
        assert f["lateral_offset_m"] == pytest.approx(e["lateral_offset_m"], abs=1e-4)


def test_committed_fixtures_are_consistent():
    path = FIXTURES / "ground_truth.json"
    if not path.is_file():
        pytest.fail(f"{path} missing: run `edge-fixtures --out fixtures/` (see fixtures/README.md)")
    gt = json.loads(path.read_text())
    _check_fixtures(FIXTURES, gt)
    assert len(gt["frames"]) >= 20
    segs = {e["segment"] for e in gt["frames"]}
    assert {"straight", "curved_left", "curved_right", "weeds_shadows"} <= segs
    assert any(e["field"]["radius_m"] != 0 for e in gt["frames"])
    # heading and offset change smoothly within a segment
    for seg in segs:
        hd = [e["heading_deg"] for e in gt["frames"] if e["segment"] == seg]
        assert all(abs(a - b) < 6 for a, b in zip(hd[:-1], hd[1:], strict=True)), seg


def test_committed_stream_fixtures_are_a_camera_rate_drive():
    """fixtures/stream (``edge-fixtures --stream``): consecutive frames speed / fps apart, small steering."""
    root = FIXTURES / "stream"
    path = root / "ground_truth.json"
    if not path.is_file():
        pytest.fail(f"{path} missing: run `edge-fixtures --out fixtures/stream --frames 48 --stream` (fixtures/README.md)")
    gt = json.loads(path.read_text())
    _check_fixtures(root, gt)
    st = gt["stream"]
    assert st["step_m"] == pytest.approx(st["speed_m_s"] / st["fps"])
    segs = [e["segment"] for e in gt["frames"]]
    for seg in dict.fromkeys(segs):
        fr = [e for e in gt["frames"] if e["segment"] == seg]
        assert len(fr) >= 8, seg
        for a, b in zip(fr[:-1], fr[1:], strict=True):
            d = math.hypot(b["pose"]["x"] - a["pose"]["x"], b["pose"]["y"] - a["pose"]["y"])
            assert d == pytest.approx(st["step_m"], rel=0.05), seg
            assert abs(b["heading_deg"] - a["heading_deg"]) < 1.0, seg


def test_stream_generator_is_deterministic(tmp_path):
    args = ["--frames", "8", "--seed", "2", "--width", "320", "--height", "180", "--stream", "--fps", "30"]
    assert main(["--out", str(tmp_path / "a"), *args]) == 0
    assert main(["--out", str(tmp_path / "b"), *args]) == 0
    ga, gb = (json.loads((tmp_path / n / "ground_truth.json").read_text()) for n in "ab")
    assert json.dumps(ga["frames"]) == json.dumps(gb["frames"]) and ga["stream"]["fps"] == 30
    assert "--stream --fps 30" in ga["generator"]
    assert main(["--out", str(tmp_path / "c"), "--stream", "--fps", "0"]) == 2
