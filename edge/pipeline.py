"""One frame through every stage: tiles -> model -> stitched mask -> rows -> steering.

``Pipeline(cfg).process(frame)`` returns a ``Result`` with per-stage wall times
(``time.perf_counter``, milliseconds) under the keys ``tile``, ``infer``, ``stitch``,
``rows``, ``row_ends`` (where the plants stop, ``edge.row_ends``), ``steering`` and ``total``.

The mask is stitched straight at the working resolution (``RowsConfig.work_height`` px
high, the frame's aspect ratio kept); rows are extracted there and scaled to frame px.
"""

from __future__ import annotations

import time
from dataclasses import dataclass, field
from typing import Literal

import cv2
import numpy as np

from edge.config import Config
from edge.evidence import Quality, frame_quality, strong_support
from edge.inference import RowModel
from edge.row_ends import RowEnd, find_row_ends, green_map
from edge.rows import Row, extract_rows
from edge.rows.frame import to_frame
from edge.rows.track import follow_rows
from edge.source import Frame
from edge.steering import SteeringEstimate, SteeringEstimator, _intrinsics_at
from edge.tiling import (
    TilePlan,
    check_frame,
    cut_scaled,
    plan_tiles,
    scale_frame,
    scale_interpolation,
    stitch,
)

STAGES = ("quality", "tile", "infer", "stitch", "rows", "row_ends", "steering")


@dataclass
class Result:
    """The outcome for one frame.

    mask : (h, w) float32 row probabilities at the WORKING resolution; frame px = mask px
        times ``mask_scale`` (sx, sy). ``mask_at(frame_hw)`` resizes it to the frame.
    rows : rows in frame px. timings_ms : stage -> ms (see ``STAGES``) plus ``total``.
    """

    frame: Frame
    mask: np.ndarray
    mask_scale: tuple[float, float]
    rows: list[Row]
    steering: SteeringEstimate
    timings_ms: dict[str, float] = field(default_factory=dict)
    threshold: float = 0.5
    quality: Quality | None = None
    rows_source: Literal["search", "track"] = "search"  # the full row search, or the last frame's rows followed

    def mask_at_frame(self) -> np.ndarray:
        """(H, W) float32 probabilities at the frame's own resolution."""
        h, w = self.frame.bgr.shape[:2]
        if self.mask.shape == (h, w):
            return self.mask
        return cv2.resize(self.mask, (w, h), interpolation=cv2.INTER_LINEAR)

    def binary_mask(self) -> np.ndarray:
        """(H, W) uint8 0/255 mask at frame resolution (probability >= threshold)."""
        return np.where(self.mask_at_frame() >= self.threshold, 255, 0).astype(np.uint8)


@dataclass
class Front:
    """A frame after ``Pipeline.front``: its working-resolution mask, quality and stage times."""

    frame: Frame
    mask: np.ndarray
    quality: Quality
    timings: dict[str, float]
    start: float  # perf_counter at the front's start, s
    scaled: np.ndarray | None = None  # the frame as resized for the tiles (reused for the plant evidence)


@dataclass(frozen=True)
class _Followed:
    """The rows of a stream's last frame, for ``edge.rows.track`` (working px, after the evidence check)."""

    rows: list[Row]
    seq: int
    stamp_ns: int
    shape: tuple[int, int]
    run: int  # frames followed since the last full search


class Pipeline:
    """Holds the model session, the tile plans per frame size and the steering state."""

    def __init__(self, cfg: Config | None = None, model: RowModel | None = None) -> None:
        self.cfg = cfg or Config()
        m = self.cfg.model
        self.model = model or RowModel.from_config(m)
        self.threshold = float(m.threshold if m.threshold is not None else self.model.info.threshold)
        self.steering = SteeringEstimator(self.cfg.steering)
        self._plans: dict[tuple[int, int], TilePlan] = {}
        self._followed: _Followed | None = None
        self.rows_source: Literal["search", "track"] = "search"  # how the last ``rows`` call found its rows
        self.track_miss = "first"  # ... and why it did not follow the last frame's rows: off, first (none),
        # gap (not a later frame of the stream, or too long after it), redetect, or follow_rows' reason

    def reset(self) -> None:
        """Forget the stream: the steering state and the last frame's rows (the next frame is searched
        afresh). For callers that feed unrelated images through one pipeline (``edge-eval``)."""
        self.steering.reset()
        self._followed = None

    @property
    def rows_threshold(self) -> float:
        """The probability above which rows are found: ``rows.threshold_share`` x the mask threshold."""
        return self.threshold * self.cfg.rows.threshold_share

    def plan(self, width: int, height: int) -> TilePlan:
        key = (width, height)
        if key not in self._plans:
            t = self.cfg.tiling
            self._plans[key] = plan_tiles(width, height, t.tile_size, t.min_overlap, t.mode)
        return self._plans[key]

    def decode_need(self, width: int, height: int) -> tuple[int, int]:
        """(w, h), px: the least of a ``width`` x ``height`` frame the model needs, its tile plan's
        scaled size at the model's input side (a source may decode a JPEG reduced to this or more,
        ``edge.source.decode_image``)."""
        plan = self.plan(width, height)
        k = self.model.input_size / plan.tile
        return max(1, round(plan.scaled_w * k)), max(1, round(plan.scaled_h * k))

    def work_size(self, width: int, height: int) -> tuple[int, int]:
        """(w, h) of the working-resolution mask for a frame, px (never larger than the frame)."""
        wh = min(self.cfg.rows.work_height, height)
        return max(1, round(width * wh / height)), wh

    def tile_probs(self, bgr: np.ndarray, timings: dict[str, float] | None = None
                   ) -> tuple[np.ndarray, TilePlan]:
        """(N, s, s) float32 model outputs for the frame's tiles, and the tile plan."""
        w, h = check_frame(bgr)
        return self._tile_probs(bgr, w, h, {} if timings is None else timings)[:2]

    def _tile_probs(self, bgr: np.ndarray, w: int, h: int, t: dict[str, float]
                    ) -> tuple[np.ndarray, TilePlan, np.ndarray]:
        """``tile_probs`` of a frame already checked to be (h, w, 3) uint8, and the frame resized for
        the tiles (``edge.tiling.scale_frame``)."""
        t0 = time.perf_counter()
        plan = self.plan(w, h)
        scaled = scale_frame(bgr, plan, self.model.input_size, checked=True)
        tiles = cut_scaled(scaled, plan, self.model.input_size)
        t1 = time.perf_counter()
        probs = self.model.predict(tiles)
        t2 = time.perf_counter()
        t["tile"], t["infer"] = (t1 - t0) * 1e3, (t2 - t1) * 1e3
        return probs, plan, scaled

    def stitch(self, probs: np.ndarray, plan: TilePlan, out_hw: tuple[int, int]) -> np.ndarray:
        """Tile outputs -> (h, w) float32 mask of the whole frame at ``out_hw`` (rows, cols) px."""
        return stitch(probs, plan, out_hw, feather=self.cfg.tiling.feather)

    def mask(self, bgr: np.ndarray, timings: dict[str, float] | None = None) -> np.ndarray:
        """Stitched (h, w) float32 probabilities at working resolution for one BGR frame."""
        w, h = check_frame(bgr)
        return self._mask(bgr, w, h, {} if timings is None else timings)[0]

    def _mask(self, bgr: np.ndarray, w: int, h: int, t: dict[str, float]) -> tuple[np.ndarray, np.ndarray]:
        """``mask`` of a frame already checked to be (h, w, 3) uint8, and the frame resized for the tiles."""
        probs, plan, scaled = self._tile_probs(bgr, w, h, t)
        t2 = time.perf_counter()
        ww, wh = self.work_size(w, h)
        mask = self.stitch(probs, plan, (wh, ww))
        t["stitch"] = (time.perf_counter() - t2) * 1e3
        return mask, scaled

    def rows(self, work_mask: np.ndarray, frame_wh: tuple[int, int], frame: Frame | None = None) -> list[Row]:
        """Rows of a working-resolution mask, in frame px (frame_wh = (width, height)), found above
        ``rows_threshold``. With ``frame`` (call in frame order) the rows of the stream's previous frame
        are followed into this one when ``rows.track`` is on and this mask confirms them
        (``edge.rows.track``); else, and at least every ``track_redetect_every`` frames, the full search
        runs. ``rows_source`` says which did."""
        c = self.cfg.rows
        found, last, self._followed = None, self._followed, None
        if not c.track or frame is None:
            self.track_miss = "off"
        elif last is None:
            self.track_miss = "first"
        elif (frame.seq <= last.seq or last.shape != work_mask.shape[:2]
              or not 0 <= frame.stamp_ns - last.stamp_ns <= c.track_max_gap_s * 1e9):
            self.track_miss = "gap"
        elif last.run + 1 >= c.track_redetect_every:
            self.track_miss = "redetect"
        else:
            found, self.track_miss = follow_rows(work_mask, last.rows, c, self.rows_threshold, self.threshold)
        self.rows_source = "search" if found is None else "track"
        if found is None:
            found = extract_rows(work_mask, c, threshold=self.rows_threshold)
            need = c.min_strong_support
            if need > 0:  # evidence: the mask must reach the model threshold itself along the row
                found = [r for r in found if strong_support(work_mask, r.points, self.threshold) >= need]
        if c.track and frame is not None and found:
            run = 0 if self.rows_source == "search" else last.run + 1
            self._followed = _Followed(found, frame.seq, frame.stamp_ns, work_mask.shape[:2], run)
        # to the frame's px, rows on the mask's borders still on the frame's (edge.rows.frame)
        return [to_frame(r, work_mask.shape[:2], frame_wh) for r in found]

    def green(self, bgr: np.ndarray, work_hw: tuple[int, int], scaled: np.ndarray | None = None) -> np.ndarray:
        """(h, w) bool plant evidence at working resolution ``work_hw``: ``edge.row_ends.green_map`` of
        the frame area-resized to it. ``scaled`` (the frame as the tile stage resized it, ``Front.scaled``)
        is that very image when it has the working size and was area-resized (or not resized): then
        it is reused instead of resizing the frame again (the same pixels, so the same map)."""
        h, w = bgr.shape[:2]
        if (scaled is not None and scaled.shape[:2] == tuple(work_hw)
                and scale_interpolation(w, h, work_hw[1], work_hw[0]) in (None, cv2.INTER_AREA)):
            return green_map(scaled)
        return green_map(cv2.resize(bgr, (work_hw[1], work_hw[0]), interpolation=cv2.INTER_AREA))

    def row_ends(self, work_mask: np.ndarray, rows: list[Row], frame: Frame,
                 scaled: np.ndarray | None = None) -> list[RowEnd | None] | None:
        """Where each row's plants stop (``edge.row_ends``), or None when not looked for (end of row off,
        no intrinsics, no rows). Uses ``frame.depth`` when the frame carries it; ``scaled``: see ``green``."""
        e = self.cfg.steering.end_of_row
        if not e.enabled or frame.intrinsics is None or not rows:
            return None
        h, w = frame.bgr.shape[:2]
        plants = self.green(frame.bgr, work_mask.shape, scaled) if e.plant_evidence else None
        return find_row_ends(work_mask, rows, (w, h), _intrinsics_at(frame.intrinsics, w, h), self.cfg.steering.mount,
                             threshold=self.rows_threshold, max_gap_m=e.max_gap_m, max_range_m=e.max_range_m,
                             depth=frame.depth, plants=plants)

    def process(self, frame: Frame, age_s: float | None = None, waited_s: float = 0.0) -> Result:
        """Run every stage on one frame (rows in frame px, steering updated). ``age_s``: the frame's
        age when its command goes out, s (steering latency compensation); None: ``waited_s`` (how long
        the frame waited before this call, s) plus the time this call took."""
        return self.finish(self.front(frame), age_s, waited_s)

    def front(self, frame: Frame) -> Front:
        """The first half of ``process``: quality, tiles, inference and stitching (no state is
        touched, so the front of frame N+1 may run while ``finish`` runs on frame N)."""
        start = time.perf_counter()
        timings: dict[str, float] = {}
        w, h = check_frame(frame.bgr)  # the one check of the frame: the stages below trust it
        quality = frame_quality(frame.bgr, self.cfg.quality)
        timings["quality"] = (time.perf_counter() - start) * 1e3
        mask, scaled = self._mask(frame.bgr, w, h, timings)
        e = self.cfg.steering.end_of_row
        keep = e.enabled and e.plant_evidence and frame.intrinsics is not None  # else row_ends will not use it
        return Front(frame, mask, quality, timings, start, scaled if keep else None)

    def finish(self, front: Front, age_s: float | None = None, waited_s: float = 0.0) -> Result:
        """The second half of ``process``: rows and steering (updates the steering state: call it
        in frame order, from one thread). ``age_s`` / ``waited_s`` as in ``process`` (the time since
        ``front`` started counts, so a wait between the two halves is included)."""
        frame, mask, quality, timings, start = front.frame, front.mask, front.quality, front.timings, front.start
        h, w = frame.bgr.shape[:2]  # checked in front()
        t3 = time.perf_counter()
        sx, sy = w / mask.shape[1], h / mask.shape[0]
        rows = self.rows(mask, (w, h), frame)  # always run: it also checks the model's mask (MaskError)
        source = self.rows_source
        if quality.verdict == "no_rows":  # a frame unfit to look at shows no rows, whatever the mask
            rows, self._followed = [], None
        t4 = time.perf_counter()
        ends = self.row_ends(mask, rows, frame, front.scaled)
        t4b = time.perf_counter()
        steer = self.steering.update(rows, (w, h), frame.intrinsics, frame.stamp_ns, note=quality.reason,
                                     degraded=quality.verdict == "degraded", row_ends=ends,
                                     age_s=waited_s + time.perf_counter() - start if age_s is None else age_s)
        t5 = time.perf_counter()
        timings["rows"], timings["row_ends"] = (t4 - t3) * 1e3, (t4b - t4) * 1e3
        timings["steering"] = (t5 - t4b) * 1e3
        timings["total"] = (t5 - start) * 1e3
        return Result(frame=frame, mask=mask, mask_scale=(sx, sy), rows=rows, steering=steer,
                      timings_ms=timings, threshold=self.threshold, quality=quality, rows_source=source)
