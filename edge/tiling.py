"""Frame -> square model tiles -> one stitched probability mask in frame coordinates.

Two modes (``TilingConfig.mode``):

``tiles`` (default; the paper found it better than squashing)
    The frame is scaled so its SHORT side equals the tile side (512 px: the height of a
    landscape frame) and the long side is covered by the fewest overlapping square tiles
    with at least ``min_overlap`` px of overlap, spread evenly (a 16:9 frame gives two).
    Tile masks are blended with linear ramps (``feather`` px wide) across each seam:
    ``mask = sum_i w_i * p_i / sum_i w_i``, so constant tiles stitch to the same constant.

``squash``
    The whole frame is resized (anisotropically) into one tile; its mask is resized back.

Coordinates: "scaled" px are frame px times ``TilePlan.scale_x/scale_y``; tile offsets are in
scaled px (x right, y down, origin top-left). The model output side ``s`` may differ from the
tile side; ``stitch`` maps each output pixel straight to the requested output grid.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from functools import lru_cache

import cv2
import numpy as np

#: most tiles one frame may be cut into. A 16:9 frame needs 2, 32:9 needs 4; far more means a
#: frame of an absurd aspect ratio (a 1x4000 px frame would need ~4600 tiles, GBs of tensors)
#: or a min_overlap close to the tile side: refused with a TilingError instead.
MAX_TILES = 32


class TilingError(ValueError):
    """A frame or tile array of the wrong shape/type (the message names the problem)."""


def check_frame(bgr: object) -> tuple[int, int]:
    """(width, height) of a non-empty (H, W, 3) uint8 BGR frame, px; TilingError otherwise."""
    if (not isinstance(bgr, np.ndarray) or bgr.ndim != 3 or bgr.shape[2] != 3 or bgr.dtype != np.uint8
            or bgr.shape[0] == 0 or bgr.shape[1] == 0):
        desc = f"{bgr.dtype} {bgr.shape}" if isinstance(bgr, np.ndarray) else type(bgr).__name__
        raise TilingError(f"frame must be a non-empty (H, W, 3) uint8 BGR array, got {desc}")
    return int(bgr.shape[1]), int(bgr.shape[0])


@dataclass(frozen=True)
class TilePlan:
    """How one frame size is cut into tiles.

    frame_w, frame_h : frame size, px.
    tile : tile side, px (scaled frame px).
    scaled_w, scaled_h : size the frame is resized to before cutting, px.
    offsets : top-left corner of each tile in the scaled frame, px, left->right / top->bottom.
    mode : "tiles" or "squash".
    """

    frame_w: int
    frame_h: int
    tile: int
    scaled_w: int
    scaled_h: int
    offsets: tuple[tuple[int, int], ...]
    mode: str = "tiles"

    @property
    def n(self) -> int:
        return len(self.offsets)

    @property
    def scale_x(self) -> float:
        """Scaled px per frame px along x."""
        return self.scaled_w / self.frame_w

    @property
    def scale_y(self) -> float:
        return self.scaled_h / self.frame_h

    @property
    def overlap(self) -> int:
        """Least overlap between neighbouring tiles, scaled px (0 for a single tile)."""
        if self.n < 2:
            return 0
        steps = [max(b[0] - a[0], b[1] - a[1]) for a, b in zip(self.offsets, self.offsets[1:], strict=False)]
        return self.tile - max(steps)


def _axis_offsets(length: int, tile: int, min_overlap: int) -> list[int]:
    if length <= tile:
        return [0]
    step_max = tile - min_overlap
    n = max(2, math.ceil((length - min_overlap) / step_max))
    return [round(i * (length - tile) / (n - 1)) for i in range(n)]


def plan_tiles(frame_w: int, frame_h: int, tile: int = 512, min_overlap: int = 64,
               mode: str = "tiles") -> TilePlan:
    """Plan the tiles for a ``frame_w`` x ``frame_h`` frame (px).

    ``tiles``: scale so the short side is ``tile`` px, then cover the long side with evenly
    spaced tiles overlapping by at least ``min_overlap`` scaled px (landscape frames tile
    along x, portrait frames along y). ``squash``: one tile, the frame resized to tile x tile.
    A plan of more than ``MAX_TILES`` tiles is refused (TilingError naming the frame size).
    """
    if frame_w <= 0 or frame_h <= 0:
        raise TilingError(f"frame size must be positive, got {frame_w}x{frame_h}")
    if tile <= 0 or not 0 <= min_overlap < tile:
        raise TilingError(f"need tile > 0 and 0 <= min_overlap < tile, got tile={tile}, min_overlap={min_overlap}")
    if mode == "squash":
        return TilePlan(frame_w, frame_h, tile, tile, tile, ((0, 0),), "squash")
    if mode != "tiles":
        raise TilingError(f"unknown tiling mode {mode!r} (expected 'tiles' or 'squash')")
    scale = tile / min(frame_w, frame_h)
    sw = tile if frame_w <= frame_h else max(tile, round(frame_w * scale))
    sh = tile if frame_h <= frame_w else max(tile, round(frame_h * scale))
    long_side = max(sw, sh)
    n = 1 if long_side <= tile else max(2, math.ceil((long_side - min_overlap) / (tile - min_overlap)))
    if n > MAX_TILES:
        raise TilingError(f"a {frame_w}x{frame_h} frame needs {n} tiles of {tile} px with min_overlap "
                          f"{min_overlap} (at most {MAX_TILES}): use tiling mode 'squash', a smaller "
                          f"min_overlap, or crop the frame")
    xs = _axis_offsets(sw, tile, min_overlap)
    ys = _axis_offsets(sh, tile, min_overlap)
    return TilePlan(frame_w, frame_h, tile, sw, sh, tuple((x, y) for y in ys for x in xs), "tiles")


def cut_tiles(bgr: np.ndarray, plan: TilePlan, out_side: int | None = None, checked: bool = False) -> np.ndarray:
    """Resize the frame to the plan's scaled size and cut it: (N, side, side, 3) uint8 (BGR).

    ``checked``: the caller has already run ``check_frame`` on this frame (the pipeline checks a
    frame once). ``out_side`` (default: ``plan.tile``) is the side the tiles are delivered at: with the model's
    input side here, the frame is resized ONCE straight to ``out_side / tile`` of the scaled size
    and cut there (same tile geometry, one resize instead of two). Resizing is bilinear while the
    scale is >= 0.75 and area averaging below that (noise and thin plants alias otherwise).
    """
    return cut_scaled(scale_frame(bgr, plan, out_side, checked), plan, out_side)


def scale_interpolation(w: int, h: int, sw: int, sh: int) -> int | None:
    """The cv2 interpolation ``scale_frame`` resizes a ``w`` x ``h`` frame to ``sw`` x ``sh`` px with
    (None: no resize): bilinear down to 0.75 of the size (fast, little aliasing), area averaging for
    stronger shrinking."""
    if (sw, sh) == (w, h):
        return None
    return cv2.INTER_AREA if min(sw / w, sh / h) < 0.75 else cv2.INTER_LINEAR


def scale_frame(bgr: np.ndarray, plan: TilePlan, out_side: int | None = None, checked: bool = False) -> np.ndarray:
    """The frame resized to the plan's scaled size times ``out_side / plan.tile``: (sh, sw, 3) uint8
    (the frame itself when no resize is needed). ``cut_scaled`` cuts it into tiles."""
    w, h = (int(bgr.shape[1]), int(bgr.shape[0])) if checked else check_frame(bgr)
    if (w, h) != (plan.frame_w, plan.frame_h):
        raise TilingError(f"frame is {w}x{h} but the tile plan is for {plan.frame_w}x{plan.frame_h}")
    t = plan.tile if out_side is None else int(out_side)
    k = t / plan.tile
    sw, sh = max(t, round(plan.scaled_w * k)), max(t, round(plan.scaled_h * k))
    interp = scale_interpolation(w, h, sw, sh)
    return bgr if interp is None else cv2.resize(bgr, (sw, sh), interpolation=interp)


def cut_scaled(scaled: np.ndarray, plan: TilePlan, out_side: int | None = None) -> np.ndarray:
    """Tiles (N, side, side, 3) uint8 of a frame already resized by ``scale_frame``."""
    t = plan.tile if out_side is None else int(out_side)
    k = t / plan.tile
    sh, sw = scaled.shape[:2]
    out = np.empty((plan.n, t, t, 3), dtype=np.uint8)
    for i, (x, y) in enumerate(plan.offsets):
        xo, yo = min(round(x * k), sw - t), min(round(y * k), sh - t)
        out[i] = scaled[yo:yo + t, xo:xo + t]
    return out


@lru_cache(maxsize=64)
def _ramp_weights(s: int, ramp: float, left: bool, right: bool, top: bool, bottom: bool) -> np.ndarray:
    """(s, s) float32 blend weights: 1 inside, linear ramp over ``ramp`` px at seam sides."""
    idx = np.arange(s, dtype=np.float32) + 0.5
    wx = np.ones(s, np.float32)
    wy = np.ones(s, np.float32)
    if ramp > 0:
        r = np.clip(idx / ramp, 0.0, 1.0)
        if left:
            wx = np.minimum(wx, r)
        if right:
            wx = np.minimum(wx, r[::-1])
        if top:
            wy = np.minimum(wy, r)
        if bottom:
            wy = np.minimum(wy, r[::-1])
    w = np.outer(wy, wx).astype(np.float32)
    w.setflags(write=False)
    return w


def stitch(tile_probs: np.ndarray, plan: TilePlan, out_hw: tuple[int, int] | None = None,
           feather: int = 48) -> np.ndarray:
    """Blend tile masks into one (H, W) float32 mask covering the whole frame.

    tile_probs : (N, s, s) float probabilities at model output resolution (any s).
    out_hw : output (height, width), px; default the frame size. Frame px map to output px by
        plain scaling, so a smaller ``out_hw`` gives a working-resolution mask of the frame.
    feather : blend ramp width at seams, tile px (capped at the tiles' overlap).
    """
    probs = np.asarray(tile_probs)
    if probs.ndim != 3 or probs.shape[0] != plan.n or probs.shape[1] != probs.shape[2]:
        raise TilingError(f"expected tile masks of shape ({plan.n}, s, s), got {probs.shape}")
    out_h, out_w = (plan.frame_h, plan.frame_w) if out_hw is None else (int(out_hw[0]), int(out_hw[1]))
    if out_h <= 0 or out_w <= 0:
        raise TilingError(f"output size must be positive, got {out_h}x{out_w}")
    probs = probs.astype(np.float32, copy=False)
    s = probs.shape[1]
    # output px per tile-output px, along x and y
    kx = (out_w / plan.scaled_w) * (plan.tile / s)
    ky = (out_h / plan.scaled_h) * (plan.tile / s)
    if plan.n == 1 and plan.offsets[0] == (0, 0) and plan.scaled_w == plan.scaled_h == plan.tile:
        p = probs[0]
        if p.shape == (out_h, out_w):
            return p.copy()
        shrink = out_w * out_h < s * s
        return cv2.resize(p, (out_w, out_h), interpolation=cv2.INTER_AREA if shrink else cv2.INTER_LINEAR)
    # pre-shrink strongly downsampled tiles so the bilinear warp below does not alias
    if min(kx, ky) < 0.5:
        s2 = max(2, round(s * min(kx, ky) * 2))
        probs = np.stack([cv2.resize(p, (s2, s2), interpolation=cv2.INTER_AREA) for p in probs])
        kx, ky = kx * s / s2, ky * s / s2
        s = s2
    ramp = min(feather, plan.overlap) * s / plan.tile if plan.n > 1 else 0.0
    acc = np.zeros((out_h, out_w), np.float32)
    wsum = np.zeros((out_h, out_w), np.float32)  # per frame, not cached: peak memory as before
    for p, (w, m, (r0, r1, c0, c1)) in zip(probs, _stitch_geometry(plan, out_h, out_w, s, float(ramp), kx, ky),
                                           strict=True):
        size = (c1 - c0, r1 - r0)
        acc[r0:r1, c0:c1] += cv2.warpAffine(p * w, m, size, flags=cv2.INTER_LINEAR,
                                            borderMode=cv2.BORDER_CONSTANT, borderValue=0.0)
        wsum[r0:r1, c0:c1] += cv2.warpAffine(w, m, size, flags=cv2.INTER_LINEAR,
                                             borderMode=cv2.BORDER_CONSTANT, borderValue=0.0)
    covered = wsum > 1e-6
    np.divide(acc, wsum, out=acc, where=covered)  # in place (no second canvas); uncovered pixels are 0
    acc[~covered] = 0.0
    return acc


@lru_cache(maxsize=16)
def _stitch_geometry(plan: TilePlan, out_h: int, out_w: int, s: int, ramp: float, kx: float, ky: float
                     ) -> tuple[tuple[np.ndarray, np.ndarray, tuple[int, int, int, int]], ...]:
    """What ``stitch`` needs per tile that depends on the plan only, once per plan and output size: the
    tile's blend weights (contiguous), its warp matrix and its footprint (r0, r1, c0, c1) in the
    output. Small arrays, read-only."""
    xs = sorted({o[0] for o in plan.offsets})
    ys = sorted({o[1] for o in plan.offsets})
    warps = []
    for x0, y0 in plan.offsets:
        w = np.ascontiguousarray(_ramp_weights(s, ramp, x0 != xs[0], x0 != xs[-1], y0 != ys[0], y0 != ys[-1]))
        # pixel-centre mapping: (u + 0.5) * k + offset_out = x_out + 0.5
        ox = x0 * out_w / plan.scaled_w
        oy = y0 * out_h / plan.scaled_h
        m = np.array([[kx, 0.0, ox + 0.5 * kx - 0.5], [0.0, ky, oy + 0.5 * ky - 0.5]], np.float64)
        # only warp into the tile's own footprint (cheaper than the whole canvas)
        c0 = max(0, math.floor(ox) - 1)
        c1 = min(out_w, math.ceil(ox + s * kx) + 1)
        r0 = max(0, math.floor(oy) - 1)
        r1 = min(out_h, math.ceil(oy + s * ky) + 1)
        m[0, 2] -= c0
        m[1, 2] -= r0
        m.setflags(write=False)
        warps.append((w, m, (r0, r1, c0, c1)))
    return tuple(warps)
