"""edge.rows.track and ``rows.track``: the previous frame's rows followed into the next frame, and
never trusted where this frame's mask does not show them."""

from __future__ import annotations

import cv2
import numpy as np
import pytest

from edge.config import Config, RowsConfig
from edge.pipeline import Pipeline
from edge.rows import MaskError, extract_rows
from edge.rows.track import follow_rows
from edge.source import Frame

H, W = 256, 455
THR, STRONG = 0.4, 0.5


def fan(shift: float = 0.0, xs: tuple[float, ...] = (-0.35, 0.05, 0.5, 0.95, 1.35), curve: float = 0.0,
        width: int = 5, top: int = 0) -> np.ndarray:
    """A float32 (H, W) row mask: rows x_bottom = f W + shift converging on a vanishing point above
    the image (a field seen from a pitched camera), each bent by ``curve`` px at mid height."""
    m = np.zeros((H, W), np.float32)
    vx, vy = 0.5 * W, -0.6 * H
    for f in xs:
        xb = f * W + shift
        ys = np.linspace(H - 1, top, 40)
        t = (H - 1 - ys) / (H - 1 - vy)
        x = xb + (vx - xb) * t + curve * np.sin(np.pi * (H - 1 - ys) / (H - 1))
        pts = np.round(np.stack([x, ys], axis=1) * 4).astype(np.int32)
        cv2.polylines(m, [pts], False, 0.9, width, cv2.LINE_AA, shift=2)
    return m


def _search(mask: np.ndarray):
    return extract_rows(mask, RowsConfig(), threshold=THR)


def _x_at(rows, y):
    return np.array([float(r.x_at(y)) for r in rows])


@pytest.mark.parametrize("shift", [0.0, 2.0, -4.0, 9.0])
def test_rows_a_few_px_on_are_followed_where_the_search_finds_them(shift):
    prev = _search(fan())
    new_mask = fan(shift)
    rows, why = follow_rows(new_mask, prev, RowsConfig(), THR, STRONG)
    assert why == "followed"
    ref = _search(new_mask)
    assert len(rows) == len(ref) == len(prev)
    for y in (H - 1.0, 0.75 * H, 0.5 * H):
        assert np.abs(_x_at(rows, y) - _x_at(ref, y)).max() < 1.0
    assert np.abs(np.array([r.x_bottom for r in rows]) - [r.x_bottom for r in ref]).max() < 1.0
    assert np.abs(np.array([r.angle_deg for r in rows]) - [r.angle_deg for r in ref]).max() < 0.5
    assert all(0.9 <= r.confidence <= 1.0 for r in rows)


def test_curved_rows_are_followed_as_curves():
    cfg = RowsConfig()
    prev = extract_rows(fan(0.0, xs=(0.15, 0.85), curve=-20.0), cfg, threshold=THR)
    assert len(prev) == 2 and all(r.curved for r in prev)
    new_mask = fan(3.0, xs=(0.15, 0.85), curve=-20.0)
    rows, why = follow_rows(new_mask, prev, cfg, THR, STRONG)
    assert why == "followed" and [r.curved for r in rows] == [p.curved for p in prev]
    ref = extract_rows(new_mask, cfg, threshold=THR)
    for y in np.linspace(H - 1, 0.35 * H, 8):
        assert np.abs(_x_at(rows, y) - _x_at(ref, y)).max() < 1.5


def test_a_wrong_previous_frame_cannot_lock_in():
    """Rows half a spacing off (on the soil between the real ones): nothing is followed."""
    prev = _search(fan(0.5 * 0.45 * W))  # the same field, shifted by half a spacing
    rows, why = follow_rows(fan(), prev, RowsConfig(), THR, STRONG)
    assert rows is None, why


def test_a_row_the_set_skips_runs_the_full_search():
    """The mask shows a row between two followed ones (one the last frame missed, or a field whose
    rows are not these): nothing is followed."""
    prev = _search(fan(xs=(0.05, 0.95)))
    rows, why = follow_rows(fan(xs=(0.05, 0.5, 0.95)), prev, RowsConfig(), THR, STRONG)
    assert (rows, why) == (None, "untracked")


def test_a_row_coming_into_view_beside_the_rows_is_found_by_the_next_full_search(pipe_cfg):
    pipe = Pipeline(pipe_cfg)
    n = pipe.cfg.rows.track_redetect_every
    three, four = fan(xs=(0.05, 0.5, 0.95)), fan(xs=(-0.35, 0.05, 0.5, 0.95))
    assert len(pipe.rows(three, (1280, 720), _frame(0, 0.0))) == 3
    counts = [len(pipe.rows(four, (1280, 720), _frame(i, i / 30))) for i in range(1, n + 1)]
    assert counts == [3] * (n - 1) + [4]  # followed meanwhile, the search at the n-th frame


@pytest.mark.parametrize("case", ["empty", "rows_end_low", "one_row_gone", "faint"])
def test_rows_the_mask_no_longer_shows_are_not_followed(case):
    """End of the field, a lost row, a mask below the model threshold: the full search decides."""
    prev = _search(fan())
    new_mask = {"empty": np.zeros((H, W), np.float32),
                "rows_end_low": fan(top=int(0.75 * H)),
                "one_row_gone": fan(xs=(-0.35, 0.05, 0.95, 1.35)),
                "faint": fan() * (0.45 / 0.9)}[case]
    rows, why = follow_rows(new_mask, prev, RowsConfig(), THR, STRONG)
    assert rows is None, why


@pytest.mark.parametrize("bad", ["nan", "above_one", "uint8", "3d"])
def test_a_mask_that_is_not_a_probability_map_is_left_to_the_search(bad):
    prev = _search(fan())
    m = fan()
    m = {"nan": np.where(m > 0.5, np.nan, m).astype(np.float32), "above_one": m * 2,
         "uint8": (m * 255).astype(np.uint8), "3d": m[..., None]}[bad]
    assert follow_rows(m, prev, RowsConfig(), THR, STRONG) == (None, "input")


def _frame(seq: int, stamp_s: float) -> Frame:
    return Frame(seq=seq, stamp_ns=int(round(stamp_s * 1e9)), bgr=np.zeros((720, 1280, 3), np.uint8))


@pytest.fixture(scope="module")
def pipe_cfg() -> Config:
    return Config.model_validate({"model": {"threads": 1}})


def test_the_pipeline_follows_consecutive_frames_and_searches_every_nth(pipe_cfg):
    pipe = Pipeline(pipe_cfg)
    n = pipe.cfg.rows.track_redetect_every
    seen = []
    for i in range(3 * n):
        rows = pipe.rows(fan(0.5 * i), (1280, 720), _frame(i, i / 30))
        seen.append(pipe.rows_source)
        assert len(rows) == 5
    assert seen == (["search"] + ["track"] * (n - 1)) * 3
    assert pipe.track_miss == "followed"


def test_the_pipeline_searches_after_a_gap_or_without_a_stream(pipe_cfg):
    pipe = Pipeline(pipe_cfg)
    pipe.rows(fan(), (1280, 720), _frame(0, 0.0))
    pipe.rows(fan(), (1280, 720), _frame(2, 1 / 15))  # the loop dropped a frame: still the same stream
    assert pipe.rows_source == "track"
    pipe.rows(fan(), (1280, 720), _frame(3, 1.0))  # the next one, but a second later
    assert (pipe.rows_source, pipe.track_miss) == ("search", "gap")
    pipe.rows(fan(), (1280, 720), _frame(3, 1.0 + 1 / 30))  # not a later frame (a second source)
    assert (pipe.rows_source, pipe.track_miss) == ("search", "gap")
    pipe.rows(fan(), (1280, 720), _frame(4, 1.0 + 1 / 15))
    assert pipe.rows_source == "track"
    pipe.rows(fan(), (1280, 720), _frame(5, 1.0))  # the clock went back
    assert (pipe.rows_source, pipe.track_miss) == ("search", "gap")
    pipe.rows(fan(), (1280, 720))  # no frame: a single image (edge-detect, edge-eval)
    assert (pipe.rows_source, pipe.track_miss) == ("search", "off")
    off = Pipeline(Config.model_validate({"model": {"threads": 1}, "rows": {"track": False}}))
    for i in range(3):
        off.rows(fan(), (1280, 720), _frame(i, i / 30))
        assert (off.rows_source, off.track_miss) == ("search", "off")


def test_the_pipeline_still_rejects_a_broken_mask_while_following(pipe_cfg):
    pipe = Pipeline(pipe_cfg)
    pipe.rows(fan(), (1280, 720), _frame(0, 0.0))
    bad = fan()
    bad[100, 100] = np.nan
    with pytest.raises(MaskError):
        pipe.rows(bad, (1280, 720), _frame(1, 1 / 30))


def test_followed_rows_are_the_frames_rows_in_frame_px(pipe_cfg):
    """The followed rows go through the same frame mapping as searched ones (borders kept)."""
    search = Pipeline(Config.model_validate({"model": {"threads": 1}, "rows": {"track": False}}), )
    track = Pipeline(pipe_cfg, model=search.model)
    track.rows(fan(), (1280, 720), _frame(0, 0.0))
    got = track.rows(fan(1.0), (1280, 720), _frame(1, 1 / 30))
    assert track.rows_source == "track"
    ref = search.rows(fan(1.0), (1280, 720))
    assert len(got) == len(ref)
    for g, r in zip(got, ref, strict=True):
        assert abs(g.x_bottom - r.x_bottom) < 2.5  # 1 working px = 2.8 frame px
        near = g.points[0]  # the near end on the frame's bottom or side border, as the search's
        assert near[1] == pytest.approx(719.0) or near[0] in (0.0, 1279.0)
        assert np.allclose(near, r.points[0], atol=3.0)


def test_reset_forgets_the_stream(pipe_cfg):
    """``Pipeline.reset`` (edge-eval calls it before every image): the next frame is searched afresh."""
    pipe = Pipeline(pipe_cfg)
    pipe.rows(fan(), (1280, 720), _frame(0, 0.0))
    pipe.reset()
    pipe.rows(fan(), (1280, 720), _frame(1, 1 / 30))
    assert (pipe.rows_source, pipe.track_miss) == ("search", "first")
