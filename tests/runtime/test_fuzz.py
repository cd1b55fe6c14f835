"""Fuzz (issue 7): hypothesis over masks, tile plans and frame sizes.

Contract under test: valid input never raises; invalid input raises only the documented,
named exceptions (``TilingError`` / ``MaskError``, both ``ValueError`` subclasses) with a
message that says what is wrong -- never a raw OpenCV/numpy/onnxruntime error.
The model is the real 1x1-conv ONNX graph of tests/support/daemon.py on real onnxruntime.
"""

from __future__ import annotations

import math
import re
from pathlib import Path

import cv2
import numpy as np
import pytest
from hypothesis import HealthCheck, example, given, settings
from hypothesis import strategies as st
from hypothesis.extra import numpy as hnp
from support.daemon import tiny_model

from edge.config import Config
from edge.inference import RowModel
from edge.pipeline import Pipeline, Result
from edge.rows import MaskError, Row, extract_rows
from edge.source import Frame, Intrinsics
from edge.steering import STATUSES, SteeringEstimator
from edge.tiling import MAX_TILES, TilingError, cut_tiles, plan_tiles, stitch

FUZZ = settings(deadline=None, max_examples=40, suppress_health_check=[HealthCheck.too_slow,
                                                                        HealthCheck.function_scoped_fixture])
MODEL_SIDE = 64  # the tiny model's input side: keeps each example cheap on a shared CPU


@pytest.fixture(scope="module")
def model(tmp_path_factory: pytest.TempPathFactory) -> RowModel:
    return RowModel(tiny_model(tmp_path_factory.mktemp("fuzz") / "tiny64.onnx", size=MODEL_SIDE), threads=1)


def _too_many_tiles(e: TilingError, w: int, h: int) -> None:
    """The one refusal of a valid frame: tiles mode would need more than MAX_TILES tiles."""
    msg = str(e)
    m = re.search(r"needs (\d+) tiles", msg)
    assert m and int(m.group(1)) > MAX_TILES, msg
    assert f"{w}x{h}" in msg and "squash" in msg and "min_overlap" in msg, msg


def _clear(e: BaseException) -> None:
    """A documented error: a named ValueError subclass with a real message (not a bare repr)."""
    assert isinstance(e, (TilingError, MaskError)), f"{type(e).__name__}: {e}"
    msg = str(e)
    assert len(msg) > 15 and "Traceback" not in msg and "cv::" not in msg, msg


# ------------------------------------------------------------------------------------------ tile plans

sides = st.one_of(st.integers(1, 16), st.integers(1, 4000), st.sampled_from([1, 2, 63, 64, 65, 511, 512, 513,
                                                                              3000, 4000]))


@FUZZ
@given(w=sides, h=sides, tile=st.integers(-4, 1100), overlap=st.integers(-4, 1100),
       mode=st.sampled_from(["tiles", "squash", "mosaic", ""]))
@example(w=1, h=4000, tile=512, overlap=64, mode="tiles")      # ~4600 tiles: refused, not GBs of tensors
@example(w=4000, h=3000, tile=512, overlap=64, mode="tiles")
@example(w=1280, h=720, tile=512, overlap=511, mode="tiles")   # overlap ~ tile: hundreds of tiles
@example(w=1, h=1, tile=64, overlap=0, mode="tiles")
def test_any_tile_plan_is_valid_or_a_named_error(w, h, tile, overlap, mode):
    try:
        p = plan_tiles(w, h, tile, overlap, mode)
    except TilingError as e:
        _clear(e)
        valid_args = tile > 0 and 0 <= overlap < tile and mode in ("tiles", "squash")
        if valid_args:  # only a frame too elongated for its tile/overlap may be refused
            assert mode == "tiles"
            _too_many_tiles(e, w, h)
        return
    assert tile > 0 and 0 <= overlap < tile and mode in ("tiles", "squash")
    assert 1 <= p.n <= MAX_TILES
    assert (p.frame_w, p.frame_h) == (w, h)
    assert p.scaled_w >= tile and p.scaled_h >= tile
    if mode == "tiles":
        assert min(p.scaled_w, p.scaled_h) == tile  # short side scaled to the tile side
        assert abs(p.scaled_w / p.scaled_h - w / h) <= (w / h) * 2 / tile + 1e-9 or min(w, h) == max(w, h)
    # the tiles lie inside the scaled frame and cover all of it, overlapping by >= min_overlap
    cover = np.zeros((p.scaled_h, p.scaled_w), bool) if p.scaled_w * p.scaled_h <= 4e6 else None
    for x, y in p.offsets:
        assert 0 <= x <= p.scaled_w - tile and 0 <= y <= p.scaled_h - tile
        if cover is not None:
            cover[y:y + tile, x:x + tile] = True
    if cover is not None:
        assert cover.all()
    if p.n > 1:
        assert p.overlap >= overlap


@FUZZ
@given(w=st.integers(1, 4000), h=st.integers(1, 3000), tile=st.integers(64, 640), overlap_frac=st.floats(0, 0.9),
       mode=st.sampled_from(["tiles", "squash"]), out_side=st.integers(8, 96), feather=st.integers(0, 200),
       out_h=st.integers(1, 300), out_w=st.integers(1, 300), value=st.floats(0.0, 1.0))
def test_cut_and_stitch_any_plan(w, h, tile, overlap_frac, mode, out_side, feather, out_h, out_w, value):
    """Cut at any output side, stitch to any output size: constant tiles stitch to the constant."""
    try:
        p = plan_tiles(w, h, tile, int(overlap_frac * tile), mode)
    except TilingError as e:  # too many tiles for this aspect: named, nothing else
        _clear(e)
        _too_many_tiles(e, w, h)
        return
    frame = np.full((h, w, 3), 90, np.uint8)
    tiles = cut_tiles(frame, p, out_side=out_side)
    assert tiles.shape == (p.n, out_side, out_side, 3) and tiles.dtype == np.uint8
    assert np.all(tiles == 90)  # every tile pixel comes from the frame (no padding, no garbage)
    probs = np.full((p.n, out_side, out_side), value, np.float32)
    mask = stitch(probs, p, (out_h, out_w), feather=feather)
    assert mask.shape == (out_h, out_w) and mask.dtype == np.float32
    np.testing.assert_allclose(mask, value, atol=1e-4)


@FUZZ
@given(data=st.data())
def test_stitch_and_cut_reject_mismatched_input_by_name(data):
    p = plan_tiles(1280, 720, 512, 64)
    bad_tiles = data.draw(st.sampled_from([
        np.zeros((3, 16, 16), np.float32),      # wrong count
        np.zeros((2, 16, 8), np.float32),       # not square
        np.zeros((2, 16), np.float32),          # wrong rank
        np.zeros((0, 16, 16), np.float32),
    ]))
    with pytest.raises(TilingError) as e:
        stitch(bad_tiles, p)
    _clear(e.value)
    out_hw = data.draw(st.sampled_from([(0, 10), (10, 0), (-1, 5)]))
    with pytest.raises(TilingError) as e:
        stitch(np.zeros((2, 16, 16), np.float32), p, out_hw)
    _clear(e.value)
    frame = data.draw(st.sampled_from([
        np.zeros((720, 1280), np.uint8), np.zeros((720, 1280, 4), np.uint8), np.zeros((720, 1280, 3), np.float32),
        np.zeros((720, 1281, 3), np.uint8), np.zeros((1280, 720, 3), np.uint8), [[0]], None]))
    with pytest.raises(TilingError) as e:
        cut_tiles(frame, p)
    _clear(e.value)


# ------------------------------------------------------------------------------------------ masks

mask_dtypes = st.sampled_from([np.uint8, np.bool_, np.float16, np.float32, np.float64, np.int8, np.int16,
                               np.int32, np.uint16, np.int64, np.complex64])


@FUZZ
@given(arr=hnp.arrays(mask_dtypes, hnp.array_shapes(min_dims=0, max_dims=4, min_side=0, max_side=72)),
       threshold=st.one_of(st.floats(0.01, 0.99), st.sampled_from([0.0, 1.0, -0.5, 2.0, float("nan")])))
def test_any_mask_gives_sane_rows_or_a_mask_error(arr, threshold):
    """Any dtype, any shape, any values (NaN, inf, out of range): rows or MaskError."""
    try:
        rows = extract_rows(arr, threshold=threshold)
    except MaskError as e:
        _clear(e)
        return
    assert arr.ndim in (2, 3) and 0 < threshold < 1
    h, w = arr.shape[:2]
    for r in rows:
        assert isinstance(r, Row) and np.isfinite(r.points).all() and math.isfinite(r.angle_deg)
        assert 0.0 <= r.confidence <= 1.0 and math.isfinite(r.x_bottom)
        assert r.points[:, 0].min() >= -0.5 and r.points[:, 0].max() <= w - 0.5


@FUZZ
@given(h=st.integers(1, 200), w=st.integers(1, 200), seed=st.integers(0, 2**16),
       poison=st.sampled_from(["none", "nan", "inf", "-inf", "above", "below"]),
       dtype=st.sampled_from([np.float16, np.float32, np.float64]))
def test_probability_masks_with_poisoned_pixels(h, w, seed, poison, dtype):
    """Float probability masks: one poisoned pixel (NaN/inf/out of range) -> a MaskError naming it."""
    rng = np.random.default_rng(seed)
    m = rng.random((h, w)).astype(dtype)
    value = {"nan": np.nan, "inf": np.inf, "-inf": -np.inf, "above": 1.5, "below": -0.5}.get(poison)
    if value is not None:
        m[rng.integers(h), rng.integers(w)] = value
    if value is None:
        rows = extract_rows(m)
        assert all(np.isfinite(r.points).all() for r in rows)
        return
    with pytest.raises(MaskError) as e:
        extract_rows(m)
    _clear(e.value)
    assert ("NaN" in str(e.value)) if poison in ("nan", "inf", "-inf") else ("[0, 1]" in str(e.value))


@pytest.mark.filterwarnings("error")
@pytest.mark.parametrize("value", [1e300, -1e300, 3.5e38])
def test_float64_masks_beyond_float32_are_out_of_range_not_infinite(value):
    """A float64 value float32 cannot hold is reported as the range it is, without a cast warning."""
    m = np.zeros((16, 16), np.float64)
    m[3, 4] = value
    with pytest.raises(MaskError, match=r"probabilities in \[0, 1\], got range") as e:
        extract_rows(m)
    _clear(e.value)


@pytest.mark.parametrize("thing", [None, 3, "mask", [[0, 1], [1, 0]], np.float32(0.5)])
def test_non_arrays_are_mask_errors(thing):
    with pytest.raises(MaskError, match="numpy array|2-D"):
        extract_rows(thing)


# ------------------------------------------------------------------------------------------ the pipeline

def _frame_image(w: int, h: int, lines: list[tuple[float, float, float, float]], layout: str) -> np.ndarray:
    img = np.empty((h, w, 3), np.uint8)
    img[:] = (40, 70, 110)  # soil, BGR
    for x0, y0, x1, y1 in lines:
        cv2.line(img, (int(x0 * (w - 1)), int(y0 * (h - 1))), (int(x1 * (w - 1)), int(y1 * (h - 1))),
                 (40, 160, 40), max(1, min(w, h) // 40))
    if layout == "flipped":      # negative strides
        return img[:, ::-1]
    if layout == "fortran":
        return np.asfortranarray(img)
    if layout == "view":         # a window of a larger buffer
        big = np.zeros((h + 2, w + 4, 3), np.uint8)
        big[1:-1, 2:-2] = img
        return big[1:-1, 2:-2]
    return img


frame_sizes = st.one_of(
    st.tuples(st.integers(1, 4000), st.integers(1, 3000)),
    st.tuples(st.integers(1, 24), st.integers(1, 24)),
    st.sampled_from([(1, 1), (4000, 3000), (3000, 4000), (1280, 720), (720, 1280), (4000, 1), (1, 3000),
                     (64, 64), (640, 64), (64, 640), (513, 511)]),
)
line_sets = st.lists(st.tuples(*[st.floats(0, 1)] * 4), max_size=4)


@FUZZ
@given(size=frame_sizes, lines=line_sets, mode=st.sampled_from(["tiles", "squash"]), tile=st.integers(64, 700),
       overlap_frac=st.floats(0, 0.8), feather=st.integers(0, 128), work_height=st.integers(64, 320),
       track=st.sampled_from(["centre_row", "centre_lane"]), intrinsics=st.booleans(),
       layout=st.sampled_from(["c", "flipped", "fortran", "view"]), stamp=st.integers(0, 2**62))
@example(size=(1, 3000), lines=[], mode="tiles", tile=512, overlap_frac=0.125, feather=48, work_height=256,
         track="centre_row", intrinsics=True, layout="c", stamp=0)
@example(size=(4000, 1), lines=[(0, 0, 1, 1)], mode="squash", tile=512, overlap_frac=0.125, feather=48,
         work_height=256, track="centre_lane", intrinsics=True, layout="flipped", stamp=1)
@example(size=(4000, 3000), lines=[(0.5, 1, 0.5, 0), (0.2, 1, 0.45, 0)], mode="tiles", tile=512, overlap_frac=0.125,
         feather=48, work_height=256, track="centre_row", intrinsics=True, layout="view", stamp=2)
@example(size=(1, 1), lines=[(0, 0, 1, 1)], mode="tiles", tile=64, overlap_frac=0.0, feather=0, work_height=64,
         track="centre_row", intrinsics=True, layout="c", stamp=3)
def test_pipeline_process_any_frame_size(model, size, lines, mode, tile, overlap_frac, feather, work_height,
                                         track, intrinsics, layout, stamp):
    """Any frame size 1x1 .. 4000x3000, any tiling/rows settings: a sane Result, or (tiles mode,
    a frame too elongated for tiles) a TilingError that names the size and suggests squash."""
    w, h = size
    cfg = Config.model_validate({
        "model": {"path": str(model.info.path), "threads": 1},
        "tiling": {"mode": mode, "tile_size": tile, "min_overlap": int(overlap_frac * tile), "feather": feather},
        "rows": {"work_height": work_height},
        "steering": {"track": track},
    })
    pipe = Pipeline(cfg, model=model)
    bgr = _frame_image(w, h, lines, layout)
    intr = Intrinsics(width=w, height=h, fx=0.9 * w, fy=0.9 * w, cx=(w - 1) / 2, cy=(h - 1) / 2) if intrinsics else None
    frame = Frame(seq=1, stamp_ns=stamp, bgr=bgr, intrinsics=intr, name="fuzz")
    try:
        res = pipe.process(frame)
    except TilingError as e:
        _clear(e)
        assert mode == "tiles"
        _too_many_tiles(e, w, h)
        return
    assert isinstance(res, Result)
    ww, wh = pipe.work_size(w, h)
    assert res.mask.shape == (wh, ww) and res.mask.dtype == np.float32
    assert np.isfinite(res.mask).all() and res.mask.min() >= -1e-5 and res.mask.max() <= 1 + 1e-5
    assert res.binary_mask().shape == (h, w)
    for r in res.rows:
        assert np.isfinite(r.points).all()
        assert r.points[:, 0].min() >= -1.0 and r.points[:, 0].max() <= w
        assert r.points[:, 1].min() >= -1.0 and r.points[:, 1].max() <= h
    s = res.steering
    assert s.status in STATUSES and math.isfinite(s.yaw_rate) and abs(s.yaw_rate) <= cfg.steering.max_yaw_rate
    assert (s.status == "no_rows") == (not res.rows)
    if s.stop:
        assert s.linear_speed == 0.0 and s.yaw_rate == 0.0
    for v in (s.heading_error_deg, s.lateral_offset_px, s.heading_error_rad, s.lateral_offset_m):
        assert v is None or math.isfinite(v)
    assert all(math.isfinite(t) and t >= 0 for t in res.timings_ms.values())


def test_pipeline_finds_rows_on_a_frame_it_fuzzes(model):
    """The fuzzed pipeline is the working one: three drawn green rows come out as rows."""
    pipe = Pipeline(Config.model_validate({"model": {"path": str(model.info.path), "threads": 1},
                                           "tiling": {"mode": "squash", "tile_size": 64, "min_overlap": 16},
                                           "rows": {"work_height": 128}}), model=model)
    w, h = 320, 180
    lines = [(xb, 1.0, 0.5 + (xb - 0.5) * 0.45, 0.0) for xb in (0.2, 0.5, 0.8)]
    res = pipe.process(Frame(seq=0, stamp_ns=0, bgr=_frame_image(w, h, lines, "c"), name="rows"))
    assert len(res.rows) == 3 and res.steering.status == "tracking"


@pytest.mark.parametrize(("bgr", "words"), [
    (np.zeros((48, 64), np.uint8), "(H, W, 3) uint8"),
    (np.zeros((48, 64, 4), np.uint8), "(H, W, 3) uint8"),
    (np.zeros((48, 64, 1), np.uint8), "(H, W, 3) uint8"),
    (np.zeros((48, 64, 3), np.float32), "(H, W, 3) uint8"),
    (np.zeros((48, 64, 3), np.uint16), "(H, W, 3) uint8"),
    (np.zeros((64,), np.uint8), "(H, W, 3) uint8"),
    (np.zeros((), np.uint8), "(H, W, 3) uint8"),
    (np.zeros((0, 64, 3), np.uint8), "non-empty"),
    (np.zeros((48, 0, 3), np.uint8), "non-empty"),
    (None, "(H, W, 3) uint8"),
    ([[[0, 0, 0]]], "(H, W, 3) uint8"),
])
@pytest.mark.parametrize("mode", ["tiles", "squash"])
def test_pipeline_names_a_bad_frame_array(model, bgr, words, mode):
    pipe = Pipeline(Config.model_validate({"model": {"path": str(model.info.path), "threads": 1},
                                           "tiling": {"mode": mode, "tile_size": 64, "min_overlap": 16}}), model=model)
    with pytest.raises(TilingError) as e:
        pipe.process(Frame(seq=0, stamp_ns=0, bgr=bgr, name="bad"))
    _clear(e.value)
    assert words in str(e.value)


def _model_variant(path: Path, kind: str) -> Path:
    """A 1x1-conv model whose output is NaN everywhere, or raw logits outside [0, 1]."""
    from onnx import TensorProto, helper, numpy_helper

    w = np.full((1, 3, 1, 1), np.nan if kind == "nan" else 5.0, np.float32)
    nodes = [helper.make_node("Conv", ["input", "w"], ["probs" if kind == "logits" else "z"])]
    if kind != "logits":
        nodes.append(helper.make_node("Sigmoid", ["z"], ["probs"]))
    g = helper.make_graph(nodes, kind, [helper.make_tensor_value_info("input", TensorProto.FLOAT, ["N", 3, 64, 64])],
                          [helper.make_tensor_value_info("probs", TensorProto.FLOAT, ["N", 1, 64, 64])],
                          [numpy_helper.from_array(w, "w")])
    m = helper.make_model(g, opset_imports=[helper.make_opsetid("", 17)])
    m.ir_version = 8
    path.write_bytes(m.SerializeToString())
    return path


@pytest.mark.parametrize(("kind", "words"), [("nan", "NaN"), ("logits", "[0, 1]")])
def test_a_model_with_bad_outputs_gives_a_mask_error(tmp_path, kind, words):
    m = RowModel(_model_variant(tmp_path / f"{kind}.onnx", kind), threads=1)
    pipe = Pipeline(Config.model_validate({"model": {"path": str(m.info.path), "threads": 1},
                                           "tiling": {"mode": "squash", "tile_size": 64, "min_overlap": 16}}), model=m)
    with pytest.raises(MaskError, match=words.replace("[", r"\[").replace("]", r"\]")) as e:
        pipe.process(Frame(seq=0, stamp_ns=0, bgr=np.full((120, 160, 3), 100, np.uint8), name="x"))
    _clear(e.value)


# ------------------------------------------------------------------------------------------ steering

finite = st.floats(-1e4, 1e4)
anything = st.one_of(finite, st.sampled_from([float("nan"), float("inf"), -float("inf"), 0.0]))


@pytest.mark.filterwarnings("ignore::RuntimeWarning")  # fx = 0 / NaN intrinsics: numpy warns, steering copes
@FUZZ
@given(rows=st.lists(st.tuples(anything, anything, anything, st.floats(0, 1)), max_size=6),
       w=st.integers(1, 4000), h=st.integers(1, 3000), intr=st.one_of(st.none(), st.tuples(anything, anything)),
       stamps=st.lists(st.integers(0, 2**62), min_size=1, max_size=4))
def test_steering_survives_any_rows(rows, w, h, intr, stamps):
    """Rows with any (also non-finite) geometry and any intrinsics: a finite, bounded command."""
    est = SteeringEstimator()
    objs = []
    for xb, xt, angle, conf in rows:
        pts = np.array([[xb, h - 1.0], [xt, 0.0]], np.float32)
        objs.append(Row(points=pts, angle_deg=angle, x_bottom=xb, confidence=conf, curved=False))
    intrinsics = None
    if intr is not None:
        intrinsics = Intrinsics(width=w, height=h, fx=intr[0], fy=intr[0], cx=intr[1], cy=(h - 1) / 2)
    for t in sorted(stamps):
        s = est.update(objs, (w, h), intrinsics, t)
        assert s.status in STATUSES
        assert math.isfinite(s.yaw_rate) and abs(s.yaw_rate) <= est.cfg.max_yaw_rate
        assert 0.0 <= s.confidence <= 1.0
        if s.stop:
            assert s.linear_speed == 0.0 and s.yaw_rate == 0.0
    stop = est.no_camera(stamps[-1], "fuzz")
    assert stop.stop and stop.status == "no_camera"

