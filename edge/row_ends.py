"""Row ends, per frame: where the plants stop along each row, in the image and on the ground.

For every row found (``edge.rows.Row``, frame px) the working-resolution mask is sampled along
the row's polyline, one sample per mask row (image y), as the largest probability within
``band_px`` mask px of the polyline. Each sample's image y is put on the ground (flat ground,
``edge.camera.pixel_to_ground``: robot frame, x forward, metres from the point under the camera)
and the samples at or above the threshold are the row's *support*.

A row *ends* where its support stops and at least ``max_gap_m`` of row beyond it is visible with
no support: a shorter empty stretch is a gap (reported in ``gaps_m``), and a row whose support
runs to the far edge of what can be trusted (``max_range_m`` or the image top) has no end in view.
The distance of the end is taken from the image (the ground model) and, when the frame carries
aligned depth (``Frame.depth``, uint16 mm, 0 = no data), from the depth of the pixels at the
last plant: the range of those pixels gives the ground distance independently of the camera's
pitch (``forward = sqrt(range^2 - height^2 - lateral^2)``).

:func:`field_end` fuses the rows of one frame into the end of the FIELD for the tracked row: its
own end, confirmed by neighbours that end at the same distance, and vetoed by a neighbour seen
continuing beyond it (the tracked row only has a gap there).

Confidences are 0..1. Depth is optional everywhere: image folders have none.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from functools import lru_cache
from typing import TYPE_CHECKING

import cv2
import numpy as np

from edge import camera

if TYPE_CHECKING:
    from edge.rows import Row
    from edge.types import CameraMount, Intrinsics


@dataclass(frozen=True)
class RowEnd:
    """Where one row's plants stop.

    near_m / far_m: ground distance ahead (m, robot frame x) of the nearest / farthest support
        sample of the row's first stretch (before its end or the edge of view).
    end: True when the row is seen to end (``far_m`` is then the last plant's distance).
    end_y_px, end_x_px: frame px of the end (the last supported sample), None without an end.
    distance_m: the end's distance ahead from the image, m; None without an end.
    depth_distance_m: the same from aligned depth, m; None without depth (or without valid depth).
    confidence, depth_confidence: 0..1 for the two distances.
    gaps_m: (start, stop) ground distances of unsupported stretches inside the row, m.
    visible_m: the farthest ground distance along the row the samples cover (trusted range), m.
    """

    near_m: float | None
    far_m: float | None
    end: bool
    end_y_px: float | None = None
    end_x_px: float | None = None
    distance_m: float | None = None
    depth_distance_m: float | None = None
    confidence: float = 0.0
    depth_confidence: float = 0.0
    gaps_m: tuple[tuple[float, float], ...] = ()
    visible_m: float = 0.0

    @property
    def best_m(self) -> float | None:
        """The distance to use: depth when it is at least as confident as the image, else the image."""
        if self.depth_distance_m is not None and self.depth_confidence >= self.confidence * 0.8:
            return self.depth_distance_m
        return self.distance_m

    @property
    def best_confidence(self) -> float:
        return max(self.confidence, self.depth_confidence)


@dataclass(frozen=True)
class FieldEnd:
    """The end of the field ahead of the tracked row, one frame.

    seen: an end is observed this frame (``distance_m`` set). continues: the rows are seen running
        past the trusted range with no end (evidence AGAINST an end), as opposed to no evidence.
    distance_m: ground distance ahead of the robot to the last plant, m. source: 'image' | 'depth'.
    confidence: 0..1. rows_agreeing: rows (tracked included) ending within ``agree_m`` of it.
    reentry: (x, y, heading_rad) of the configured neighbour row's end, robot frame, when it ends
        in view; heading is that row's ground direction turned by pi (the way into it from the headland).
    """

    seen: bool
    continues: bool
    distance_m: float | None = None
    source: str = "none"
    confidence: float = 0.0
    rows_agreeing: int = 0
    reentry: tuple[float, float, float] | None = None
    ends: tuple[RowEnd | None, ...] = field(default=(), repr=False)


def _work_intrinsics(intr: Intrinsics, w: int, h: int) -> Intrinsics:
    from edge.steering import _intrinsics_at

    return _intrinsics_at(intr, w, h)


def _depth_distance(depth: np.ndarray, u: float, v: float, intr: Intrinsics, mount: CameraMount,
                    win_px: int) -> tuple[float | None, float]:
    """Forward ground distance (m) of the depth pixels around frame px (u, v) and its confidence."""
    h, w = depth.shape[:2]
    iu, iv = int(round(u)), int(round(v))
    u0, u1 = max(0, iu - win_px), min(w, iu + win_px + 1)
    v0, v1 = max(0, iv - win_px), min(h, iv + win_px + 1)
    if u0 >= u1 or v0 >= v1:
        return None, 0.0
    patch = depth[v0:v1, u0:u1].astype(np.float64)
    valid = patch > 0
    if valid.sum() < 3:
        return None, 0.0
    z = float(np.median(patch[valid])) / 1000.0
    a = (u - intr.cx) / intr.fx
    b = (v - intr.cy) / intr.fy
    rng = z * math.sqrt(1.0 + a * a + b * b)
    lateral = z * a
    fwd2 = rng * rng - mount.height_m ** 2 - lateral * lateral
    if not math.isfinite(fwd2) or fwd2 <= 0:
        return None, 0.0
    return math.sqrt(fwd2), float(valid.mean())


def plant_map(bgr: np.ndarray, size: tuple[int, int]) -> np.ndarray:
    """(h, w) float32 0..1 vegetation at working resolution ``size`` = (w, h): the excess-green index
    ``2g - r - b`` of the chromatic coordinates (c / (B + G + R), robust to shading), mapped so that
    0.05 -> 0 and 0.15 -> 1. Green leaves score near 1, soil, stones and sky near 0."""
    small = cv2.resize(bgr, size, interpolation=cv2.INTER_AREA).astype(np.float32)
    tot = small.sum(axis=2) + 1.0
    b, g, r = small[..., 0] / tot, small[..., 1] / tot, small[..., 2] / tot
    return np.clip((2 * g - r - b - 0.05) / 0.10, 0.0, 1.0).astype(np.float32)


_GREEN_WEIGHTS = np.array([[-11.0, 19.0, -11.0]], np.float32)   # B, G, R


def green_map(small: np.ndarray) -> np.ndarray:
    """(h, w) bool: ``plant_map(...) >= 0.5`` of a BGR image already at working resolution, exactly.

    ``plant_map >= 0.5`` means excess green ``(2G - R - B) / (B + G + R + 1) >= 0.1`` (0.05 + 0.5 x 0.10),
    i.e. the integer test ``19 G - 11 (R + B) - 1 >= 0``. Away from 0 the integer sign decides (the
    float32 arithmetic of ``plant_map`` is off by ~1e-6, the margin is >= 1.3e-4); the pixels where it
    is exactly 0 take ``plant_map``'s float32 formula, so the result is bit for bit its threshold
    (checked on all 2^24 colours: ``runs/row_ends_ab.py --exhaustive``). Several times cheaper than
    ``plant_map``: one ``cv2.transform``, no float image.
    """
    # 19 G - 11 R - 11 B per pixel, saturated to 0..255 (exact: small integers): >= 2 green, 1 on the threshold
    score = cv2.transform(small, _GREEN_WEIGHTS)
    out = score > 1
    tie = score == 1
    if tie.any():  # exactly on the threshold: plant_map's own float32 arithmetic decides
        idx = np.flatnonzero(tie)
        px = small.reshape(-1, 3)[idx].astype(np.float32)
        tot = px.sum(axis=1) + 1.0
        bt, gt, rt = px[:, 0] / tot, px[:, 1] / tot, px[:, 2] / tot
        out.reshape(-1)[idx] = np.clip((2 * gt - rt - bt - 0.05) / 0.10, 0.0, 1.0) >= 0.5
    return out


def find_row_end(work_mask: np.ndarray, row: Row, frame_wh: tuple[int, int], intr: Intrinsics,
                 mount: CameraMount, *, threshold: float, max_gap_m: float = 1.5, max_range_m: float = 10.0,
                 band_px: int = 3, min_run_m: float = 0.4, min_gap_m: float = 0.3,
                 depth: np.ndarray | None = None, plants: np.ndarray | None = None,
                 plant_half_width_m: float = 0.06, row_bits: list[int] | None = None) -> RowEnd | None:
    """The end of one row (frame px ``row``) in a working-resolution mask; None when the row is not on the ground.

    Parameters
    ----------
    work_mask : (h, w) float32 probabilities at working resolution.
    row : the row, frame px. frame_wh : (W, H) of the frame, px. intr : frame intrinsics.
    threshold : probability at or above which a sample is support.
    max_gap_m : an empty stretch at least this long (m, along the ground) after the support ends the row.
    max_range_m : support farther than this is not trusted (m ahead).
    band_px : half width of the band around the polyline, mask px.
    min_run_m : the row needs this much supported length before its end, m.
    min_gap_m : empty stretches at least this long (and shorter than ``max_gap_m``) are reported as gaps, m.
    depth : (H, W) uint16 mm aligned with the frame, or None.
    plants : (h, w) float32 0..1 vegetation at working resolution (``plant_map``; green where >= 0.5),
        or (h, w) bool (``green_map``), or their ``green_counts``, or None. The row model's mask marks
        where a row *runs* and may carry it on into the headland (it learnt rows as lines); with
        ``plants`` a sample is support only where there is also green within ``plant_half_width_m``
        of the row (m, across it on the ground).
    row_bits : ``mask_row_bits(work_mask, threshold)``, or None to compute them here (``find_row_ends``
        computes them once for all rows).
    """
    mh, mw = work_mask.shape[:2]
    fw, fh = frame_wh
    sx, sy = fw / mw, fh / mh
    wi = _work_intrinsics(intr, mw, mh)
    ys = np.arange(mh - 1, -1, -1, dtype=np.float64)                      # near -> far (mask px)
    xs = (np.asarray(row.x_at((ys + 0.5) * sy - 0.5), np.float64) + 0.5) / sx - 0.5
    g = camera.pixel_to_ground(np.stack([xs, ys], axis=1), wi, mount)
    dist = g[:, 0]
    ok = np.isfinite(dist) & (dist > 0) & (dist <= max_range_m) & (xs >= 0) & (xs <= mw - 1)
    if ok.sum() < 4:
        return None
    ys, xs, dist = ys[ok], xs[ok], dist[ok]
    yi = ys.astype(int)
    sup, xs = _follow(work_mask, yi, xs, threshold, band_px, row_bits=row_bits)
    xi = np.clip(np.rint(xs).astype(int), 0, mw - 1)
    counts = _as_counts(plants, work_mask.shape)
    if counts is not None:
        # green (plant_map >= 0.5) anywhere within `half` px of the row, by running counts along x
        half = np.clip(np.rint(wi.fx * plant_half_width_m / np.maximum(dist, 0.1)), 1, 25).astype(int)
        lo, hi = np.maximum(xi - half, 0), np.minimum(xi + half, mw - 1) + 1
        sup &= (counts[yi + 1, hi] - counts[yi, hi]) > (counts[yi + 1, lo] - counts[yi, lo])
        sup = _drop_specks(sup, dist)
    visible = float(dist.max())
    if not sup.any():
        return RowEnd(near_m=None, far_m=None, end=False, visible_m=visible)
    # walk the supported samples near -> far; the first empty stretch >= max_gap_m ends the row
    idx = np.nonzero(sup)[0]
    d_sup = dist[idx].tolist()   # plain floats: the walk below is a Python loop
    gaps: list[tuple[float, float]] = []
    start = 0
    end_at: int | None = None
    for j in range(1, len(idx) + 1):
        nxt = d_sup[j] if j < len(idx) else visible
        gap = nxt - d_sup[j - 1]
        if gap >= max_gap_m:
            if d_sup[j - 1] - d_sup[start] >= min_run_m:
                end_at = j - 1
                break
            start = j  # a stray blob before a long empty stretch: not a row yet
            continue
        if j < len(idx) and gap >= min_gap_m:
            gaps.append((float(d_sup[j - 1]), float(nxt)))
    if start >= len(idx):
        return RowEnd(near_m=None, far_m=None, end=False, gaps_m=tuple(gaps), visible_m=visible)
    near = float(d_sup[start])
    if end_at is None:
        return RowEnd(near_m=near, far_m=float(d_sup[-1]), end=False, gaps_m=tuple(gaps), visible_m=visible)
    k = idx[end_at]
    # the mask's support runs past the last plant by half the row's width in the image (the stroke's
    # end cap, a leaf): move the end back towards the robot by half the width measured across the row
    last = idx[max(start, end_at - 4): end_at + 1]
    w_h = _support_width(work_mask, yi[last], xi[last], threshold)  # across the image row, px
    j0 = idx[max(start, end_at - 6)]
    slope = (xs[k] - xs[j0]) / (ys[k] - ys[j0]) if ys[k] != ys[j0] else 0.0  # dx/dy along the row
    half = 0.5 * w_h / (1.0 + slope * slope)   # the cap's extent along the row, in image y
    y_last = min(float(ys[k]) + half, float(mh - 1))
    x_last = float(np.interp(y_last, ys[::-1], xs[::-1]))
    g_last = camera.pixel_to_ground(np.array([[x_last, y_last]]), wi, mount)[0, 0]
    far = float(g_last) if math.isfinite(g_last) and g_last > 0 else float(dist[k])
    # confidence: support density over the metre before the end, and how far past the gap the view reaches
    before = (dist >= far - 1.0) & (dist <= far)
    density = float(sup[before].mean()) if before.any() else 0.0
    margin = visible - (far + max_gap_m)
    conf = float(np.clip(density / 0.5, 0, 1) * np.clip(0.5 + margin / 1.0, 0, 1))
    ey, ex = (y_last + 0.5) * sy - 0.5, (x_last + 0.5) * sx - 0.5
    d_depth, c_depth = None, 0.0
    if depth is not None and depth.shape[:2] == (fh, fw):
        # the range of the pixels at the last plant (low plants: close to the soil's)
        d_depth, frac = _depth_distance(depth, ex, ey, intr, mount, max(2, int(round(sy))))
        if d_depth is not None:
            c_depth = float(np.clip(frac, 0, 1) * np.clip(density / 0.5, 0, 1))
    return RowEnd(near_m=near, far_m=far, end=True, end_y_px=float(ey), end_x_px=float(ex), distance_m=far,
                  depth_distance_m=d_depth, confidence=conf, depth_confidence=c_depth, gaps_m=tuple(gaps),
                  visible_m=visible)


def green_counts(plants: np.ndarray) -> np.ndarray:
    """(h + 1, w + 1) int32 integral image (``cv2.integral``) of the green pixels (``plants`` a bool
    ``green_map`` or a float ``plant_map``, green where >= 0.5): pixels x0..x1-1 of row y hold
    ``c[y+1, x1] - c[y, x1] - c[y+1, x0] + c[y, x0]`` green ones. ``find_row_ends`` computes it once
    per frame."""
    g = plants if plants.dtype == np.bool_ else plants >= 0.5
    return cv2.integral(g.view(np.uint8) if g.flags.c_contiguous else np.ascontiguousarray(g).view(np.uint8))


def _as_counts(plants: np.ndarray | None, shape: tuple[int, int]) -> np.ndarray | None:
    """``green_counts`` of ``plants`` (a map of the mask's ``shape``, or counts already), None when absent
    or of another size."""
    if plants is None:
        return None
    if np.issubdtype(plants.dtype, np.integer) and plants.shape == (shape[0] + 1, shape[1] + 1):
        return plants
    return green_counts(plants) if plants.shape == tuple(shape) else None


@lru_cache(maxsize=8)
def _bit_sums(k: int) -> tuple[tuple[int, int], ...]:
    """For every k-bit word: (sum of the set bits' positions, number of set bits)."""
    return tuple((sum(j for j in range(k) if b >> j & 1), b.bit_count()) for b in range(1 << k))


def mask_row_bits(mask: np.ndarray, threshold: float) -> list[int]:
    """Each image row of ``mask >= threshold`` as one integer, bit x = column x (``_follow`` reads a
    band of a row as a shift and a mask of bits). ``find_row_ends`` computes them once per frame."""
    packed = np.packbits(mask >= threshold, axis=1, bitorder="little")
    nb = packed.shape[1]
    raw = packed.tobytes()
    return [int.from_bytes(raw[i * nb:(i + 1) * nb], "little") for i in range(packed.shape[0])]


def _follow(mask: np.ndarray, yi: np.ndarray, xs: np.ndarray, threshold: float, band_px: int,
            max_shift_px: float = 60.0, row_bits: list[int] | None = None) -> tuple[np.ndarray, np.ndarray]:
    """Walk the row near -> far: at each mask row the band within ``band_px`` of the polyline shifted by
    the offset of the support last found (the row's fit may drift off a curved row far away; the
    offset follows the mask, at most ``max_shift_px``). Returns (support: the band reaches
    ``threshold``, x) per row.

    The walk is sequential (each row's band depends on the rows before), so it runs in plain Python
    on ``row_bits`` (``mask_row_bits``; computed here when None): a band is a shift and a mask of bits.
    """
    w = mask.shape[1]
    n = len(yi)
    lim = float(max_shift_px)
    words = mask_row_bits(mask, threshold) if row_bits is None else row_bits
    rows = yi.tolist()
    sums = _bit_sums(2 * band_px + 1)
    sup = [False] * n
    xt = [float(x) for x in xs]
    off, rate = 0.0, 0.0   # offset from the polyline, px, and its change per mask row
    nlim = -lim
    for i in range(n):   # min/max/round of plain floats written out: the loop runs ~1000 times a frame
        x0 = xt[i]
        pred = off + rate
        if pred > lim:
            pred = lim
        elif pred < nlim:
            pred = nlim
        c = int(round(x0 + pred))
        lo = c - band_px
        if lo < 0:
            lo = 0
        hi = c + band_px + 1
        if hi > w:
            hi = w
        xt[i] = x0 + pred
        if lo >= hi:
            rate *= 0.9
            continue
        bits = (words[rows[i]] >> lo) & ((1 << (hi - lo)) - 1)
        if bits:
            sup[i] = True
            total, count = sums[bits]
            new = total / count + lo - x0      # centre of the band's support, px from the polyline
            rate = 0.5 * rate + 0.5 * (new - off)
            off = lim if new > lim else (nlim if new < nlim else new)
            xt[i] = x0 + off
        else:
            off, rate = pred, rate * 0.9
    return np.asarray(sup, np.bool_), np.asarray(xt, np.float64)


def _drop_specks(sup: np.ndarray, dist: np.ndarray, speck_m: float = 0.08, clear_m: float = 0.5) -> np.ndarray:
    """Support with lone specks removed: a run shorter than ``speck_m`` (m along the ground) with no
    other support within ``clear_m`` on either side (a weed on the row's line, e.g. in the headland)."""
    out = sup.copy()
    idx = np.flatnonzero(sup)
    if len(idx) == 0:
        return out
    brk = idx[1:] - idx[:-1] > 1
    first = idx[np.concatenate(([True], brk))]     # each run's first and last sample
    last = idx[np.concatenate((brk, [True]))]
    a, b = dist[first], dist[last]
    close = a[1:] - b[:-1] < clear_m               # run j+1 starts within clear_m of run j's end
    lone = b - a < speck_m
    lone[1:] &= ~close
    lone[:-1] &= ~close
    for j in np.flatnonzero(lone).tolist():
        out[first[j]:last[j] + 1] = False
    return out


def _support_width(mask: np.ndarray, ys: np.ndarray, xs: np.ndarray, threshold: float) -> float:
    """Median horizontal width (mask px) of the support run through (xs, ys) along image rows."""
    widths = []
    w = mask.shape[1]
    for y, x in zip(ys.tolist(), xs.tolist(), strict=True):
        x = min(max(int(x), 0), w - 1)
        line = mask[int(y)] >= threshold
        if not line[x]:
            continue
        lo = x
        while lo > 0 and line[lo - 1]:
            lo -= 1
        hi = x
        while hi < w - 1 and line[hi + 1]:
            hi += 1
        widths.append(hi - lo + 1)
    return float(np.median(widths)) if widths else 0.0


def find_row_ends(work_mask: np.ndarray, rows: list[Row], frame_wh: tuple[int, int], intr: Intrinsics | None,
                  mount: CameraMount, *, threshold: float, max_gap_m: float = 1.5, max_range_m: float = 10.0,
                  depth: np.ndarray | None = None, plants: np.ndarray | None = None) -> list[RowEnd | None]:
    """:func:`find_row_end` for every row (None for each without intrinsics or not on the ground)."""
    if intr is None:
        return [None] * len(rows)
    out: list[RowEnd | None] = []
    bits = None
    if rows:  # once for all rows
        plants = _as_counts(plants, work_mask.shape)
        bits = mask_row_bits(work_mask, threshold)
    for r in rows:
        try:
            out.append(find_row_end(work_mask, r, frame_wh, intr, mount, threshold=threshold, max_gap_m=max_gap_m,
                                    max_range_m=max_range_m, depth=depth, plants=plants, row_bits=bits))
        except (camera.CameraError, ValueError, ArithmeticError, IndexError):
            out.append(None)
    return out


def _ground_heading(row: Row, intr: Intrinsics, mount: CameraMount) -> float | None:
    try:
        return camera.row_to_ground_line(row.points.astype(np.float64), intr, mount).heading_rad
    except (camera.CameraError, ValueError, ArithmeticError, np.linalg.LinAlgError):
        return None


def field_end(rows: list[Row], ends: list[RowEnd | None], tracked: Row | None, intr: Intrinsics | None,
              mount: CameraMount, *, agree_m: float = 0.6, max_gap_m: float = 1.5, min_confidence: float = 0.2,
              reentry_side: str = "left") -> FieldEnd:
    """The end of the field for the ``tracked`` row (one of ``rows``, or an inferred row), from every row's end.

    The tracked row's own end counts when it is one of ``rows``; otherwise (inferred, e.g. the own row is
    in a gap) its neighbours' ends stand for it. An end is kept when no seen neighbour continues past it
    by more than ``max_gap_m`` (one that does proves a gap in the tracked row). Its distance is the
    confidence-weighted median of the agreeing rows' best distances (depth where available).
    """
    if intr is None or not rows or len(ends) != len(rows):
        return FieldEnd(seen=False, continues=False, ends=tuple(ends))
    by_id = {id(r): e for r, e in zip(rows, ends, strict=True)}
    own = by_id.get(id(tracked)) if tracked is not None else None
    cand = [e for e in ends if e is not None and e.end and e.best_m is not None and math.isfinite(e.best_m)
            and e.best_confidence >= min_confidence]
    continuing = [e for e in ends if e is not None and not e.end and e.far_m is not None]
    reentry = _reentry(rows, ends, tracked, intr, mount, reentry_side)
    if own is not None and any(e is own for e in cand):
        ref = own.best_m
    elif own is None and cand:
        ref = float(np.median([e.best_m for e in cand]))
    else:
        cont = own is not None and not own.end and own.far_m is not None
        return FieldEnd(seen=False, continues=cont or (own is None and bool(continuing)), reentry=reentry,
                        ends=tuple(ends))
    agree = [e for e in cand if abs(e.best_m - ref) <= agree_m]
    veto = [e for e in continuing if e.far_m is not None and e.far_m > ref + max_gap_m]
    if not agree:  # no finite end to agree on (a non-finite distance): nothing seen this frame
        return FieldEnd(seen=False, continues=False, reentry=reentry, ends=tuple(ends))
    if veto and len(veto) >= len(agree):
        return FieldEnd(seen=False, continues=True, reentry=reentry, ends=tuple(ends))
    ds = np.array([e.best_m for e in agree])
    ws = np.array([e.best_confidence for e in agree])
    order = np.argsort(ds)
    cw = np.cumsum(ws[order])
    d = float(ds[order][int(np.searchsorted(cw, 0.5 * cw[-1]))])
    src = "depth" if any(e.depth_distance_m is not None and e.best_m == e.depth_distance_m for e in agree) else "image"
    others = len(agree) - (1 if own is not None else 0)
    conf = float(np.clip(np.max(ws) * (0.6 + 0.2 * min(others, 2)) * (0.5 if veto else 1.0), 0, 1))
    return FieldEnd(seen=True, continues=False, distance_m=d, source=src, confidence=conf, rows_agreeing=len(agree),
                    reentry=reentry, ends=tuple(ends))


def _reentry(rows: list[Row], ends: list[RowEnd | None], tracked: Row | None, intr: Intrinsics,
             mount: CameraMount, side: str) -> tuple[float, float, float] | None:
    """(x, y, heading) of the end of the nearest row on ``side`` of the tracked one, robot frame, or None."""
    if tracked is None:
        return None
    ref = tracked.x_bottom
    pick = [(r, e) for r, e in zip(rows, ends, strict=True) if e is not None and e.end and e.end_x_px is not None
            and ((r.x_bottom < ref - 1.0) if side == "left" else (r.x_bottom > ref + 1.0))]
    if not pick:
        return None
    r, e = min(pick, key=lambda p: abs(p[0].x_bottom - ref))
    g = camera.pixel_to_ground(np.array([[e.end_x_px, e.end_y_px]]), intr, mount)[0]
    if not np.isfinite(g).all():
        return None
    x = e.best_m if e.best_m is not None else float(g[0])
    hd = _ground_heading(r, intr, mount)
    if hd is None:
        return None
    back = math.atan2(math.sin(hd + math.pi), math.cos(hd + math.pi))
    return float(x), float(g[1]), float(back)
