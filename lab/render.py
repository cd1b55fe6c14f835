"""Synthetic field camera frames with exact ground truth, and the ``edge-fixtures`` generator.

A flat field of crop rows is seen by the camera model of ``edge.camera`` from a robot pose.

Frames
    world: x, y on the ground, metres, z up. Row 0 passes through the origin heading along +x.
    Straight field: row k is the line y = k * spacing. Curved field (``radius_m`` = R != 0): the
    rows are concentric circles about (0, R) (R > 0: they turn LEFT, R < 0: right); row k has
    radius |R| - sign(R) * k * spacing.
    Field coordinates: ``n`` = signed lateral distance from row 0, metres, + to the left of the
    row direction; ``s`` = arc length along row 0 from the origin, metres.
    Robot pose: (x, y, yaw) in the world frame, yaw CCW positive, radians.

Rendering
    Every pixel's ground point (``edge.camera.ground_footprint``) is mapped to the world and shaded:
    soil from a tileable procedural texture (tilth height field lit by the sun, clods, stones)
    sampled with a mip pyramid chosen by the pixel's ground footprint; then every plant and weed
    in view is built as 3-D leaf polygons (petiole + blade, rising and drooping), projected with
    the camera model and painted far to near; then soft ground shadows, vignetting and sensor noise.
    All field randomness is hashed from (seed, row, plant index), so the same field looks the
    same from every pose (what the closed-loop simulator needs); only the sensor noise depends on
    the frame number.

Ground truth (``FrameTruth``)
    For every row in view: its centreline projected into the image and clipped to it, as a
    polyline ordered near -> far (y decreasing); and for the followed row (the one nearest the
    robot): ``heading_deg`` = the row's direction relative to the robot heading at the robot's
    position, degrees, + = CCW (the row turns to the robot's left), and ``lateral_offset_m`` = its
    signed perpendicular distance from the robot, metres, + = row to the robot's LEFT. These are
    the signs of ``SteeringEstimate.heading_error_rad`` / ``lateral_offset_m``.
"""

from __future__ import annotations

import argparse
import json
import math
import sys
import time
from dataclasses import dataclass, field
from functools import lru_cache
from pathlib import Path
from typing import Literal, NamedTuple

import cv2
import numpy as np
from pydantic import BaseModel, ConfigDict, Field, ValidationError

from edge.camera import d435i_intrinsics, ground_footprint, horizon_row
from edge.config import CameraMount
from edge.types import Intrinsics

# Camera pose measured from the CRDLD labels (vanishing point ~72 px above a 1280x720 frame ->
# pitch ~25 deg; adjacent rows ~600 px apart at the bottom edge -> height / spacing ~1.2).
CRDLD_MOUNT = CameraMount(height_m=0.6, pitch_deg=25.0)


class RenderError(ValueError):
    """Bad renderer input (field parameters, pose, output folder), worded for the user."""


# ---------------------------------------------------------------------------------------------
# parameters
# ---------------------------------------------------------------------------------------------

class PlantLook(BaseModel):
    """How one kind of plant is built: leaf count, sizes (metres), angles (degrees), colours (BGR)."""

    model_config = ConfigDict(extra="forbid")

    leaves: tuple[int, int] = (4, 8)                 # inclusive range of leaves per plant
    leaf_length_m: tuple[float, float] = (0.04, 0.085)  # petiole + blade
    leaf_width: tuple[float, float] = (0.45, 0.7)    # blade width / blade length
    petiole: tuple[float, float] = (0.2, 0.4)        # petiole share of the leaf length
    elevation_deg: tuple[float, float] = (25.0, 60.0)
    droop_deg: tuple[float, float] = (10.0, 45.0)    # elevation lost from base to tip
    stem_m: float = 0.0                              # leaf base height step (maize-like stems)
    bgr_lo: tuple[int, int, int] = (70, 122, 92)
    bgr_hi: tuple[int, int, int] = (115, 178, 150)
    shine: float = 0.25                              # brightness spread between leaf halves

    def mean_leaf_height_m(self, scale: float = 1.0, n: int = 6) -> float:
        """Mean height of this plant's leaf midribs above the ground, m, at size ``scale`` (the plant's mean
        size): where the visible leaf mass sits, the height at which ``label_height="canopy"`` draws a row.
        The leaves' ranges are sampled on an ``n``-point grid each, as ``_plant_leaves`` builds them (elevation
        falling linearly by the droop from base to tip; stems lift leaf ``i`` by ``i x stem_m``).

        >>> round(CROPS["sugar_beet"].mean_leaf_height_m(), 4), round(CROPS["maize"].mean_leaf_height_m(), 4)
        (0.0172, 0.1072)
        """
        q = (np.arange(n) + 0.5) / n
        length = (self.leaf_length_m[0] + q * (self.leaf_length_m[1] - self.leaf_length_m[0])) * scale
        elev = np.radians(self.elevation_deg[0] + q * (self.elevation_deg[1] - self.elevation_deg[0]))
        droop = np.radians(self.droop_deg[0] + q * (self.droop_deg[1] - self.droop_deg[0]))
        a = (np.arange(32) + 0.5) / 32  # along the midrib
        theta = elev[:, None, None] - droop[None, :, None] * a[None, None, :]
        z = np.cumsum(np.sin(theta), axis=2) / 32  # height per unit length along the midrib
        stem = self.stem_m * ((self.leaves[0] + self.leaves[1]) / 2 - 1) / 2 * scale  # mean leaf index x step
        return float(length.mean() * z.mean() + stem)


CROPS: dict[str, PlantLook] = {
    "sugar_beet": PlantLook(),
    "maize": PlantLook(leaves=(3, 6), leaf_length_m=(0.12, 0.3), leaf_width=(0.08, 0.14), petiole=(0.0, 0.05),
                       elevation_deg=(45.0, 75.0), droop_deg=(40.0, 90.0), stem_m=0.025,
                       bgr_lo=(40, 105, 60), bgr_hi=(75, 150, 110), shine=0.3),
    "lettuce": PlantLook(leaves=(8, 14), leaf_length_m=(0.05, 0.1), leaf_width=(0.8, 1.1), petiole=(0.05, 0.15),
                         elevation_deg=(15.0, 45.0), droop_deg=(0.0, 25.0),
                         bgr_lo=(60, 150, 110), bgr_hi=(110, 200, 170), shine=0.2),
    # held out: never in a training profile (``lab.render_set``), so the suite's onion and brassica sets are
    # crops no model has seen rendered: thin upright tubular leaves, and broad waxy blue-green ones
    "onion": PlantLook(leaves=(3, 6), leaf_length_m=(0.14, 0.3), leaf_width=(0.04, 0.07), petiole=(0.0, 0.02),
                       elevation_deg=(60.0, 85.0), droop_deg=(10.0, 50.0), bgr_lo=(80, 125, 85),
                       bgr_hi=(125, 165, 125), shine=0.35),
    "brassica": PlantLook(leaves=(6, 10), leaf_length_m=(0.09, 0.18), leaf_width=(0.8, 1.05), petiole=(0.1, 0.25),
                          elevation_deg=(20.0, 55.0), droop_deg=(0.0, 30.0), bgr_lo=(100, 130, 90),
                          bgr_hi=(145, 172, 130), shine=0.4),
}
WEEDS: dict[str, PlantLook] = {
    "grass": PlantLook(leaves=(2, 5), leaf_length_m=(0.04, 0.12), leaf_width=(0.05, 0.1), petiole=(0.0, 0.02),
                       elevation_deg=(40.0, 80.0), droop_deg=(30.0, 90.0), bgr_lo=(60, 130, 110),
                       bgr_hi=(100, 175, 160), shine=0.15),
    "broadleaf": PlantLook(leaves=(4, 8), leaf_length_m=(0.012, 0.035), leaf_width=(0.5, 0.8), petiole=(0.1, 0.3),
                           elevation_deg=(5.0, 35.0), droop_deg=(0.0, 20.0), bgr_lo=(60, 105, 70),
                           bgr_hi=(105, 150, 120), shine=0.15),
}


class FieldParams(BaseModel):
    """One field: crop rows, plants, weeds, soil, light. Lengths in metres, angles in degrees."""

    model_config = ConfigDict(extra="forbid")

    crop: Literal["sugar_beet", "maize", "lettuce", "onion", "brassica"] = "sugar_beet"
    row_spacing_m: float = Field(0.5, gt=0.1, le=2.0)
    radius_m: float = Field(0.0, description="0 = straight rows; > 0 rows turn left, < 0 right (radius of row 0)")
    plant_pitch_m: float = Field(0.18, gt=0.02, description="mean spacing of plants along a row")
    plant_scale: float = Field(1.0, gt=0, description="size multiplier on the crop's leaf lengths (growth stage)")
    along_jitter_m: float = Field(0.03, ge=0)
    across_jitter_m: float = Field(0.012, ge=0, description="plant scatter about the row centreline, sd")
    missing_prob: float = Field(0.06, ge=0, le=1, description="chance that a single plant is missing")
    gap_prob: float = Field(0.06, ge=0, le=1, description="chance that a 3 m stretch of row has a long gap")
    gap_length_m: tuple[float, float] = (0.5, 1.8)
    weeds_per_m2: float = Field(0.5, ge=0)
    weed_grass_share: float = Field(0.4, ge=0, le=1)
    stones: float = Field(1.0, ge=0, description="stone density multiplier (1 = ~200 stones per m2)")
    soil_bgr: tuple[int, int, int] = (98, 103, 110)
    soil_contrast: float = Field(1.0, ge=0)
    shadows: int = Field(0, ge=0, description="large soft shadow patches (trees, clouds) per 10 m of field")
    shadow_strength: float = Field(0.5, ge=0, le=0.95)
    robot_shadow: bool = Field(False, description="the robot's own shadow in front of the camera")
    tramline_every: int = Field(0, ge=0, description="a pair of tyre tracks every N rows (0 = none)")
    sun_azimuth_deg: float = Field(150.0, description="world frame, CCW from +x; the direction the light comes from")
    sun_elevation_deg: float = Field(35.0, gt=0, lt=90)
    exposure: float = Field(1.0, gt=0)
    noise_sigma: float = Field(2.0, ge=0, description="sensor noise sd, grey levels")
    max_plant_distance_m: float = Field(30.0, gt=1, description="plants farther away are drawn as row stripes")
    row_end_s: float | None = Field(None, description="the crop rows end at this arc length along row 0, m (a headland "
                                    "follows; weeds go on); None = endless rows")

    @property
    def look(self) -> PlantLook:
        return CROPS[self.crop]


class Pose(NamedTuple):
    """Robot pose on the ground: x, y (metres, world frame), yaw (rad, CCW from world +x)."""

    x: float
    y: float
    yaw: float


@dataclass
class RowTruth:
    """One row in view. ``points``: (K, 2) float32 [x, y] px, near -> far, clipped to the image."""

    index: int                 # row k (0 = the row through the world origin; + = to the left)
    points: np.ndarray
    lateral_offset_m: float    # perpendicular distance from the robot, + = row to the robot's left
    angle_deg: float           # straight-line fit, from vertical, + = far end to the right
    x_bottom: float            # that fit's x at the image bottom (y = H - 1), px

    def to_json(self) -> dict:
        return {"index": self.index, "points": np.round(self.points, 2).tolist(),
                "lateral_offset_m": round(self.lateral_offset_m, 5), "angle_deg": round(self.angle_deg, 4),
                "x_bottom": round(self.x_bottom, 2)}


@dataclass
class FrameTruth:
    """Ground truth of one rendered frame (see the module docstring for signs)."""

    pose: Pose
    rows: list[RowTruth]
    followed_row: int
    heading_deg: float
    lateral_offset_m: float
    image_size: tuple[int, int]          # (width, height)

    @property
    def followed(self) -> RowTruth | None:
        return next((r for r in self.rows if r.index == self.followed_row), None)

    def to_json(self) -> dict:
        return {"pose": {"x": round(self.pose.x, 5), "y": round(self.pose.y, 5), "yaw": round(self.pose.yaw, 6)},
                "followed_row": self.followed_row, "heading_deg": round(self.heading_deg, 4),
                "lateral_offset_m": round(self.lateral_offset_m, 5),
                "rows": [r.to_json() for r in self.rows]}


@dataclass
class Rendered:
    bgr: np.ndarray                      # (H, W, 3) uint8
    truth: FrameTruth
    timings_ms: dict[str, float] = field(default_factory=dict)


# ---------------------------------------------------------------------------------------------
# hashing: deterministic per-object random numbers
# ---------------------------------------------------------------------------------------------

def _mix(x: np.ndarray) -> np.ndarray:
    """splitmix64 finaliser on uint64 arrays (wraps modulo 2**64)."""
    x = x ^ (x >> np.uint64(30))
    x = x * np.uint64(0xBF58476D1CE4E5B9)
    x = x ^ (x >> np.uint64(27))
    x = x * np.uint64(0x94D049BB133111EB)
    return x ^ (x >> np.uint64(31))


def hash_uniform(seed: int, tag: int, a: np.ndarray, b: np.ndarray | int = 0, attr: int = 0) -> np.ndarray:
    """Uniform [0, 1) numbers that depend only on (seed, tag, a, b, attr); a and b are integer arrays."""
    a = np.asarray(a, dtype=np.int64).astype(np.uint64)
    b = np.asarray(b, dtype=np.int64).astype(np.uint64)
    m = 0xFFFFFFFFFFFFFFFF
    key = np.uint64(((seed & 0xFFFFFFFF) * 0x9E3779B97F4A7C15 + tag * 0x632BE59BD9B4E019) & m)
    salt = np.uint64((attr * 0xE7037ED1A0B428DB) & m)
    with np.errstate(over="ignore"):
        x = _mix(_mix(np.atleast_1d(key)) ^ _mix(a + np.uint64(0xD6E8FEB86659FD93)))
        x = _mix(x ^ (b * np.uint64(0xA0761D6478BD642F)) ^ salt)
    out = (x >> np.uint64(11)).astype(np.float64) * (1.0 / (1 << 53))
    return out.reshape(np.broadcast_shapes(a.shape, b.shape))


_TAG_PLANT, _TAG_GAP, _TAG_WEED, _TAG_SHADOW = 1, 2, 3, 4


# ---------------------------------------------------------------------------------------------
# field geometry
# ---------------------------------------------------------------------------------------------

class Field:
    """Field geometry and contents for ``params``; every random choice is a function of ``seed``."""

    def __init__(self, params: FieldParams | None = None, seed: int = 0):
        self.params = params or FieldParams()
        self.seed = int(seed)
        p = self.params
        if p.radius_m != 0 and abs(p.radius_m) < 3 * p.row_spacing_m:
            raise RenderError(f"field.radius_m: {p.radius_m} m is too tight for rows {p.row_spacing_m} m apart")
        if p.gap_length_m[0] > p.gap_length_m[1] or p.gap_length_m[1] > 3.0:
            raise RenderError(f"field.gap_length_m: expected (min, max) with max <= 3 m, got {p.gap_length_m}")

    # -- coordinates ------------------------------------------------------------------------
    @property
    def curved(self) -> bool:
        return self.params.radius_m != 0

    def to_field(self, x: np.ndarray, y: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """World (x, y) -> field (s along row 0, n lateral + left), metres."""
        if not self.curved:
            return x, y
        r = self.params.radius_m
        sr, ra = math.copysign(1.0, r), abs(r)
        rho = np.hypot(x, y - r)
        phi = np.arctan2(x, sr * (r - y))
        return ra * phi, sr * (ra - rho)

    def from_field(self, s: np.ndarray, n: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Field (s, n) -> world (x, y), metres."""
        if not self.curved:
            return np.asarray(s, float), np.asarray(n, float)
        r = self.params.radius_m
        sr, ra = math.copysign(1.0, r), abs(r)
        phi = np.asarray(s, float) / ra
        rho = ra - sr * np.asarray(n, float)
        return rho * np.sin(phi), r - sr * rho * np.cos(phi)

    def direction(self, s: np.ndarray | float) -> np.ndarray | float:
        """World heading of the rows (rad, CCW) at arc length ``s``."""
        if not self.curved:
            return np.zeros_like(s) if isinstance(s, np.ndarray) else 0.0
        r = self.params.radius_m
        return math.copysign(1.0, r) * (np.asarray(s) / abs(r) if isinstance(s, np.ndarray) else s / abs(r))

    def row_scale(self, k: np.ndarray | int) -> np.ndarray | float:
        """Arc length along row k per metre of arc along row 0 (1 for straight rows)."""
        if not self.curved:
            return np.ones_like(k, dtype=float) if isinstance(k, np.ndarray) else 1.0
        r = self.params.radius_m
        return (abs(r) - math.copysign(1.0, r) * np.asarray(k) * self.params.row_spacing_m) / abs(r)

    def row_exists(self, k: np.ndarray) -> np.ndarray:
        return np.asarray(self.row_scale(np.asarray(k))) > 0.05

    def truth(self, pose: Pose) -> tuple[int, float, float]:
        """(followed row k, heading error rad (+ = row CCW of the robot), lateral offset m (+ = left))."""
        s, n = self.to_field(np.array([pose.x]), np.array([pose.y]))
        sp = self.params.row_spacing_m
        k = int(np.round(n[0] / sp))
        heading = _wrap(float(self.direction(float(s[0]))) - pose.yaw)
        lateral = k * sp - float(n[0])
        if abs(heading) > math.pi / 2:   # driving against the row direction: its left is our right
            heading = _wrap(heading + math.pi)
            lateral = -lateral
        return k, heading, lateral

    # -- contents ---------------------------------------------------------------------------
    def plants(self, k_lo: int, k_hi: int, s_lo: float, s_hi: float) -> dict[str, np.ndarray]:
        """Crop plants of rows k_lo..k_hi whose arc position along row 0 lies in [s_lo, s_hi]."""
        p = self.params
        ks = np.arange(k_lo, k_hi + 1)
        ks = ks[self.row_exists(ks)]
        out_k, out_j = [], []
        for k in ks:
            sc = float(self.row_scale(int(k)))
            j = np.arange(math.floor(s_lo * sc / p.plant_pitch_m) - 1, math.ceil(s_hi * sc / p.plant_pitch_m) + 2)
            out_k.append(np.full(j.shape, k))
            out_j.append(j)
        if not out_k:
            return _empty_plants()
        k = np.concatenate(out_k)
        j = np.concatenate(out_j)
        seed = self.seed
        u = [hash_uniform(seed, _TAG_PLANT, k, j, a) for a in range(6)]
        along = (j + (u[0] - 0.5) * 2 * min(p.along_jitter_m, 0.45 * p.plant_pitch_m) / p.plant_pitch_m) * p.plant_pitch_m
        across = k * p.row_spacing_m + p.across_jitter_m * _normal(u[1], u[2])
        keep = u[3] >= p.missing_prob
        # long gaps: one candidate per 3 m stretch of each row
        seg = np.floor(along / 3.0).astype(np.int64)
        g = [hash_uniform(seed, _TAG_GAP, k, seg, a) for a in range(3)]
        glen = p.gap_length_m[0] + g[1] * (p.gap_length_m[1] - p.gap_length_m[0])
        gstart = seg * 3.0 + g[2] * (3.0 - glen)
        keep &= ~((g[0] < p.gap_prob) & (along >= gstart) & (along <= gstart + glen))
        s_ref = along / self.row_scale(k)
        keep &= (s_ref >= s_lo) & (s_ref <= s_hi)
        if p.row_end_s is not None:
            keep &= s_ref <= p.row_end_s
        x, y = self.from_field(s_ref[keep], across[keep])
        return {"x": x, "y": y, "size": 0.75 + 0.5 * u[4][keep], "u": u[5][keep], "kind": np.zeros(keep.sum(), int),
                "key": k[keep] * 1_000_003 + j[keep]}

    def weeds(self, s_lo: float, s_hi: float, n_lo: float, n_hi: float) -> dict[str, np.ndarray]:
        """Weeds with field positions in [s_lo, s_hi] x [n_lo, n_hi] (1 m cells, Poisson counts)."""
        p = self.params
        if p.weeds_per_m2 <= 0:
            return _empty_plants()
        ci = np.arange(math.floor(s_lo), math.ceil(s_hi))
        cj = np.arange(math.floor(n_lo), math.ceil(n_hi))
        ci, cj = (a.ravel() for a in np.meshgrid(ci, cj, indexing="ij"))
        slots = max(1, int(math.ceil(p.weeds_per_m2 * 3 + 4)))
        cells_i = np.repeat(ci, slots)
        cells_j = np.repeat(cj, slots)
        slot = np.tile(np.arange(slots), len(ci))
        # Poisson count per cell via its CDF at each slot index
        lam = p.weeds_per_m2
        cu = hash_uniform(self.seed, _TAG_WEED, ci, cj, 99)
        cdf = np.cumsum([math.exp(-lam) * lam**i / math.factorial(i) for i in range(slots)])
        count = np.searchsorted(cdf, cu)
        keep = slot < np.repeat(count, slots)
        key_a, key_b = cells_i * 7919 + slot, cells_j
        u = [hash_uniform(self.seed, _TAG_WEED, key_a, key_b, a) for a in range(5)]
        s = cells_i + u[0]
        n = cells_j + u[1]
        keep &= (s >= s_lo) & (s <= s_hi) & (n >= n_lo) & (n <= n_hi)
        x, y = self.from_field(s[keep], n[keep])
        kind = np.where(u[2][keep] < p.weed_grass_share, 1, 2)
        return {"x": x, "y": y, "size": 0.5 + 1.0 * u[3][keep], "u": u[4][keep], "kind": kind,
                "key": (key_a[keep] * 104729 + key_b[keep]) + 10**12}


def _empty_plants() -> dict[str, np.ndarray]:
    z = np.zeros(0)
    return {"x": z, "y": z, "size": z, "u": z, "kind": z.astype(int), "key": z.astype(np.int64)}


def _normal(u1: np.ndarray, u2: np.ndarray) -> np.ndarray:
    return np.sqrt(-2 * np.log(np.maximum(u1, 1e-12))) * np.cos(2 * np.pi * u2)


def _wrap(a: float) -> float:
    return (a + math.pi) % (2 * math.pi) - math.pi


# ---------------------------------------------------------------------------------------------
# soil texture (tileable, with a mip pyramid)
# ---------------------------------------------------------------------------------------------

SOIL_TILE_PX = 2048
SOIL_TEXEL_M = 0.002


def _tile_noise(rng: np.random.Generator, n: int, lo_m: float, hi_m: float, texel: float, beta: float = 1.0) -> np.ndarray:
    """Tileable smooth noise of unit sd on an (n, n) grid: octaves of bicubic value noise with
    feature sizes from lo_m to hi_m (metres), octave amplitude ~ size**beta."""
    out = np.zeros((n, n), np.float32)
    cell = 2 ** max(1, round(math.log2(max(lo_m / texel, 2.0))))     # powers of two keep it tileable
    while cell <= max(2, hi_m / texel) and cell <= n:
        k = max(1, n // cell)
        low = rng.standard_normal((k, k)).astype(np.float32)
        low = np.pad(low, 2, mode="wrap")
        up = cv2.resize(low, ((k + 4) * n // k, (k + 4) * n // k), interpolation=cv2.INTER_CUBIC)
        o = 2 * n // k
        out += up[o:o + n, o:o + n] * float(cell) ** beta
        cell *= 2
    return out / (out.std() + 1e-12)


@lru_cache(maxsize=4)
def soil_texture(seed: int, soil_bgr: tuple[int, int, int], stones: float, contrast: float,
                 sun_azimuth_deg: float, sun_elevation_deg: float) -> tuple[np.ndarray, ...]:
    """Mip pyramid (uint8 BGR, each level padded by 2 px wrap) of a SOIL_TILE_PX tile at SOIL_TEXEL_M m/px."""
    n, tx = SOIL_TILE_PX, SOIL_TEXEL_M
    rng = np.random.default_rng([seed, 7])
    # height field, metres: clods and lumps (3-20 cm) over a fine crumbly tilth (mm-cm)
    clod = _tile_noise(rng, n, 0.03, 0.25, tx, 1.3)
    height = (0.005 * clod + 0.003 * _tile_noise(rng, n, 0.008, 0.03, tx, 0.9)
              + 0.0008 * _tile_noise(rng, n, 0.003, 0.008, tx, 0.5))
    # cracks and hollows between clods: narrow dark valleys
    valley = np.exp(-(_tile_noise(rng, n, 0.02, 0.1, tx, 1.0) / 0.12) ** 2)
    height -= 0.0015 * valley
    gy, gx = np.gradient(height, tx)       # texture rows = world y, columns = world x
    az, el = math.radians(sun_azimuth_deg), math.radians(sun_elevation_deg)
    sun = np.array([math.cos(az) * math.cos(el), math.sin(az) * math.cos(el), math.sin(el)])
    shade = (-gx * sun[0] - gy * sun[1] + sun[2]) / np.sqrt(gx**2 + gy**2 + 1) / sun[2]
    albedo = (1.0 + 0.09 * _tile_noise(rng, n, 0.04, 0.5, tx, 0.8) + 0.08 * _tile_noise(rng, n, 0.004, 0.01, tx, 0.3)
              - 0.12 * valley)
    lum = np.clip(albedo * (0.72 + 0.28 * shade), 0.25, 1.6)
    lum = 1.0 + contrast * (lum - lum.mean())
    tint = 0.03 * _tile_noise(rng, n, 0.05, 0.5, tx, 0.5)
    base = np.array(soil_bgr, np.float32)
    img = np.empty((n, n, 3), np.float32)
    img[..., 0] = base[0] * lum * (1 - tint)
    img[..., 1] = base[1] * lum
    img[..., 2] = base[2] * lum * (1 + tint)
    _draw_stones(img, rng, stones, sun, tx)
    img = np.clip(img, 0, 255).astype(np.uint8)
    levels = []
    lev = img
    while True:
        levels.append(np.pad(lev, ((2, 2), (2, 2), (0, 0)), mode="wrap"))
        if lev.shape[0] <= 16:
            break
        lev = cv2.resize(lev, (lev.shape[1] // 2, lev.shape[0] // 2), interpolation=cv2.INTER_AREA)
    return tuple(levels)


def _draw_stones(img: np.ndarray, rng: np.random.Generator, stones: float, sun: np.ndarray, tx: float) -> None:
    """Angular light stones and chalk/flint chips (tileable: stones near an edge are drawn wrapped)."""
    n = img.shape[0]
    count = int(rng.poisson(200.0 * stones * (n * tx) ** 2))
    if count == 0:
        return
    size = np.clip(np.exp(rng.normal(math.log(0.0075), 0.7, count)), 0.002, 0.05) / tx   # radius, texels
    elong = rng.uniform(0.35, 0.95, count)
    ang = rng.uniform(0, np.pi, count)
    cx, cy = rng.uniform(0, n, count), rng.uniform(0, n, count)
    grey = rng.uniform(165, 240, count)
    warm = rng.uniform(-6, 14, count)
    sh = np.array([-sun[0], -sun[1]]) / max(math.hypot(sun[0], sun[1]), 1e-6)
    shadow = np.zeros(img.shape[:2], np.float32)
    nv = 7
    base_a = np.linspace(0, 2 * np.pi, nv, endpoint=False)
    for i in np.argsort(size):
        a = base_a + rng.uniform(-0.35, 0.35, nv)
        r = size[i] * rng.uniform(0.6, 1.0, nv)
        px, py = r * np.cos(a), r * np.sin(a) * elong[i]
        ca, sa = math.cos(ang[i]), math.sin(ang[i])
        qx, qy = px * ca - py * sa, px * sa + py * ca
        col = (grey[i] - warm[i], grey[i], grey[i] + warm[i])
        lit = tuple(min(255.0, v * 1.07) for v in col)
        m = 2 * size[i] + 4
        for ox in ((0, -n, n) if (cx[i] < m or cx[i] > n - m) else (0,)):
            for oy in ((0, -n, n) if (cy[i] < m or cy[i] > n - m) else (0,)):
                x0, y0 = cx[i] + ox, cy[i] + oy
                q = (np.column_stack([x0 + qx, y0 + qy]) * 8).astype(np.int32)
                qs = (np.column_stack([x0 + qx + sh[0] * size[i] * 0.5, y0 + qy + sh[1] * size[i] * 0.5]) * 8).astype(np.int32)
                cv2.fillPoly(shadow, [qs], 1.0, cv2.LINE_AA, 3)
                cv2.fillPoly(img, [q], col, cv2.LINE_AA, 3)
                if size[i] >= 3:
                    ql = (np.column_stack([x0 + 0.6 * qx - sh[0] * size[i] * 0.2, y0 + 0.6 * qy - sh[1] * size[i] * 0.2]) * 8)
                    cv2.fillPoly(img, [ql.astype(np.int32)], lit, cv2.LINE_AA, 3)
    shadow = cv2.GaussianBlur(shadow, (0, 0), 1.5)
    img *= (1 - 0.4 * np.clip(shadow, 0, 1))[..., None]


# ---------------------------------------------------------------------------------------------
# leaves
# ---------------------------------------------------------------------------------------------

_A = np.array([0.0, 0.12, 0.25, 0.4, 0.55, 0.7, 0.85, 1.0])      # samples along a leaf, 0 = base


def _leaves(plants: dict[str, np.ndarray], looks: list[PlantLook], scale: float, seed: int
            ) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """3-D leaf halves of all plants.

    Returns ``poly`` (L, 2, 2M, 3) world points of the two halves of each leaf, ``normal``
    (L, 2, 3) unit normals of the halves, ``colour`` (L, 3) base BGR, ``plant`` (L,) plant index.
    """
    n = len(plants["x"])
    if n == 0:
        return np.zeros((0, 2, 2 * len(_A), 3)), np.zeros((0, 2, 3)), np.zeros((0, 3)), np.zeros(0, int)
    kinds = plants["kind"]
    key = plants["key"]
    u = [hash_uniform(seed, 11, key, 0, a) for a in range(4)]
    lo = np.array([looks[k].leaves[0] for k in range(len(looks))])
    hi = np.array([looks[k].leaves[1] for k in range(len(looks))])
    nleaf = lo[kinds] + np.floor(u[0] * (hi[kinds] - lo[kinds] + 1)).astype(int)
    pid = np.repeat(np.arange(n), nleaf)
    li = np.arange(len(pid)) - np.repeat(np.cumsum(nleaf) - nleaf, nleaf)
    nl = nleaf[pid]
    kind = kinds[pid]
    lk = key[pid]
    v = [hash_uniform(seed, 12, lk, li, a) for a in range(8)]

    def rng_of(attr: str, r: np.ndarray) -> np.ndarray:
        lo_ = np.array([getattr(looks[k], attr)[0] for k in range(len(looks))])[kind]
        hi_ = np.array([getattr(looks[k], attr)[1] for k in range(len(looks))])[kind]
        return lo_ + r * (hi_ - lo_)

    size = plants["size"][pid] * np.where(kind == 0, scale, 1.0)
    length = rng_of("leaf_length_m", v[0]) * size
    # young inner leaves are smaller
    length *= np.where(li >= 4, 0.55 + 0.3 * v[7], 1.0)
    width = rng_of("leaf_width", v[1]) * length
    pet = rng_of("petiole", v[2])
    elev = np.radians(rng_of("elevation_deg", v[3]))
    droop = np.radians(rng_of("droop_deg", v[4]))
    az = 2 * np.pi * (u[1][pid] + (li + 0.35 * (v[5] - 0.5)) / nl)
    stem = np.array([looks[k].stem_m for k in range(len(looks))])[kind] * li * size
    # midrib: elevation falls linearly from base to tip
    a = _A[None, :]
    theta = elev[:, None] - droop[:, None] * a
    da = np.diff(a, axis=1, prepend=0.0) * length[:, None]
    r = np.cumsum(np.cos(theta) * da, axis=1)
    z = np.cumsum(np.sin(theta) * da, axis=1) + stem[:, None]
    ub = np.clip((a - pet[:, None]) / np.maximum(1 - pet[:, None], 1e-3), 0, 1)
    half_w = 0.5 * width[:, None] * np.sin(np.pi * ub) ** 0.7 * (1.0 + 0.35 * (1 - ub))
    half_w = np.maximum(half_w, 0.0012 * size[:, None])           # petiole strip
    ca, sa = np.cos(az)[:, None], np.sin(az)[:, None]
    cxp, cyp = plants["x"][pid][:, None], plants["y"][pid][:, None]
    mx, my = cxp + r * ca, cyp + r * sa                           # midrib, world
    fold = 0.25 + 0.25 * v[6][:, None]                            # halves rise towards the edge
    ex, ey, ez = -sa * half_w, ca * half_w, half_w * fold
    m = len(_A)
    poly = np.empty((len(pid), 2, 2 * m, 3))
    for h, sgn in ((0, 1.0), (1, -1.0)):
        poly[:, h, :m, 0], poly[:, h, :m, 1], poly[:, h, :m, 2] = mx, my, z
        poly[:, h, m:, 0] = (mx + sgn * ex)[:, ::-1]
        poly[:, h, m:, 1] = (my + sgn * ey)[:, ::-1]
        poly[:, h, m:, 2] = (z + ez)[:, ::-1]
    # half normals: cross(midrib tangent, outward edge direction), z up
    tm = np.stack([np.cos(elev - droop / 2) * ca[:, 0], np.cos(elev - droop / 2) * sa[:, 0], np.sin(elev - droop / 2)], 1)
    normal = np.empty((len(pid), 2, 3))
    for h, sgn in ((0, 1.0), (1, -1.0)):
        e = np.stack([-sgn * sa[:, 0], sgn * ca[:, 0], fold[:, 0]], 1)
        nv = np.cross(tm, e)
        nv *= np.where(nv[:, 2:3] < 0, -1.0, 1.0)
        normal[:, h] = nv / np.linalg.norm(nv, axis=1, keepdims=True)
    blo = np.array([looks[k].bgr_lo for k in range(len(looks))], float)[kind]
    bhi = np.array([looks[k].bgr_hi for k in range(len(looks))], float)[kind]
    t = plants["u"][pid][:, None]
    colour = blo + (bhi - blo) * (0.7 * t + 0.3 * v[7][:, None])
    return poly, normal, colour, pid


# ---------------------------------------------------------------------------------------------
# renderer
# ---------------------------------------------------------------------------------------------

class FieldRenderer:
    """Renders camera frames of ``field`` seen through ``intrinsics`` mounted as ``mount``."""

    def __init__(self, field: Field, intrinsics: Intrinsics | None = None, mount: CameraMount | None = None,
                 label_height_m: float = 0.0):
        self.field = field
        self.label_height_m = float(label_height_m)  # the rows of the ground truth are drawn at this height, m
        self.intr = intrinsics or d435i_intrinsics(1280, 720)
        self.mount = mount or CRDLD_MOUNT
        xy, foot = ground_footprint(self.intr, self.mount)
        self._gx, self._gy = xy[..., 0], xy[..., 1]
        self._valid = np.isfinite(self._gx)
        self._dist = np.where(self._valid, np.hypot(self._gx, self._gy), np.inf).astype(np.float32)
        fp = np.sqrt(np.nan_to_num(foot[..., 0], nan=1e3) * np.nan_to_num(foot[..., 1], nan=1e3))
        self._lod = np.log2(np.maximum(fp / SOIL_TEXEL_M, 1e-6)).astype(np.float32)
        self._gx = np.where(self._valid, self._gx, 0.0).astype(np.float32)   # sky pixels: any finite value
        self._gy = np.where(self._valid, self._gy, 0.0).astype(np.float32)
        self._levels: tuple[np.ndarray, ...] | None = None     # soil texture: built on the first render
        self._slabs: list = []
        rng = np.random.default_rng([field.seed, 17])
        self._macro = _tile_noise(rng, 256, 0.6, 20.0, 0.1, 1.0)      # 25.6 m tile, 0.1 m/px
        self._macro = np.pad(self._macro, 2, mode="wrap")
        w, h = self.intr.width, self.intr.height
        yy, xx = np.mgrid[0:h, 0:w].astype(np.float32)
        rr = np.hypot((xx - w / 2) / (w / 2), (yy - h / 2) / (h / 2))
        self._vignette = (1.0 - 0.12 * rr**2).astype(np.float32)
        hz = horizon_row(self.intr, self.mount)
        self._horizon = hz
        self._sky_rows = max(0, min(h, int(math.ceil(hz + 0.5))))

    def _build_soil(self) -> None:
        p = self.field.params
        self._levels = soil_texture(self.field.seed, tuple(p.soil_bgr), p.stones, p.soil_contrast,
                                    p.sun_azimuth_deg, p.sun_elevation_deg)
        # trilinear mip weights are pose independent: per level, the image rows it covers and its weights
        lodc = np.clip(self._lod, 0, len(self._levels) - 1)
        slabs = []
        total = np.zeros(self._lod.shape, np.float32)
        for i in range(len(self._levels)):
            wgt = (np.maximum(0.0, 1.0 - np.abs(lodc - i)) * self._valid).astype(np.float32)
            rows = np.nonzero(wgt.max(axis=1) > 0)[0]
            if len(rows):
                total += wgt
                slabs.append((i, int(rows[0]), int(rows[-1]) + 1, wgt[rows[0]:rows[-1] + 1]))
        self._slabs = [(i, r0, r1, (w_ / np.maximum(total[r0:r1], 1e-6))[..., None]) for i, r0, r1, w_ in slabs]

    # -- public ------------------------------------------------------------------------------
    def render(self, pose: Pose, frame: int = 0) -> Rendered:
        """The camera frame (BGR uint8) and its ground truth at robot ``pose``; ``frame`` seeds the sensor noise."""
        if not all(math.isfinite(v) for v in pose):
            raise RenderError(f"pose must be finite, got {pose}")
        if self._levels is None:
            self._build_soil()
        t0 = time.perf_counter()
        tm: dict[str, float] = {}
        p = self.field.params
        c, s = math.cos(pose.yaw), math.sin(pose.yaw)
        wx = (pose.x + c * self._gx - s * self._gy).astype(np.float32)
        wy = (pose.y + s * self._gx + c * self._gy).astype(np.float32)
        img = self._soil(wx, wy)
        tm["soil"] = _ms(t0)
        if p.tramline_every > 0:
            self._tramlines(img, wx, wy)
        box = self._visible_box(pose)
        t1 = time.perf_counter()
        shadow = np.zeros(img.shape[:2], np.float32)
        self._plants(img, shadow, pose, box)
        tm["plants"] = _ms(t1)
        t1 = time.perf_counter()
        self._far_rows(img, wx, wy)
        img = self._light(img, pose)
        self._sky(img)
        img = self._sensor(img, frame)
        tm["post"] = _ms(t1)
        t1 = time.perf_counter()
        truth = self.truth(pose)
        tm["truth"] = _ms(t1)
        tm["total"] = _ms(t0)
        return Rendered(bgr=img, truth=truth, timings_ms=tm)

    def truth(self, pose: Pose) -> FrameTruth:
        """Ground truth at ``pose`` (rows in view, followed row, heading and lateral offset); the rows' image
        polylines are their centre lines at ``label_height_m`` above the ground (0: on it)."""
        f = self.field
        k_f, heading, lateral = f.truth(pose)
        box = self._visible_box(pose)
        sp = f.params.row_spacing_m
        rows = []
        s0, n0 = f.to_field(np.array([pose.x]), np.array([pose.y]))
        for k in range(math.floor(box[2] / sp) - 1, math.ceil(box[3] / sp) + 2):
            if not f.row_exists(np.array([k]))[0]:
                continue
            pts = self._row_pixels(k, pose, box)
            if pts is None:
                continue
            ang, xb = _line_fit(pts, self.intr.height)
            lat = k * sp - float(n0[0])
            if abs(_wrap(float(f.direction(float(s0[0]))) - pose.yaw)) > math.pi / 2:
                lat = -lat
            rows.append(RowTruth(index=k, points=pts, lateral_offset_m=lat, angle_deg=ang, x_bottom=xb))
        rows.sort(key=lambda r: r.x_bottom)
        return FrameTruth(pose=pose, rows=rows, followed_row=k_f, heading_deg=math.degrees(heading),
                          lateral_offset_m=lateral, image_size=(self.intr.width, self.intr.height))

    # -- geometry helpers ----------------------------------------------------------------------
    def _world_to_pixel(self, pose: Pose, x: np.ndarray, y: np.ndarray, z: np.ndarray | float = 0.0
                        ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """World points -> (u, v, depth along the optical axis); depth <= 0 is behind the camera."""
        c, s = math.cos(pose.yaw), math.sin(pose.yaw)
        dx, dy = x - pose.x, y - pose.y
        rx, ry = c * dx + s * dy, -s * dx + c * dy
        t = math.radians(self.mount.pitch_deg)
        ct, st = math.cos(t), math.sin(t)
        hz = self.mount.height_m - z
        xc = -ry
        yc = -rx * st + hz * ct
        zc = rx * ct + hz * st
        with np.errstate(divide="ignore", invalid="ignore"):
            inv = np.where(zc > 1e-6, 1.0 / zc, np.nan)
        return self.intr.cx + self.intr.fx * xc * inv, self.intr.cy + self.intr.fy * yc * inv, zc

    def _visible_box(self, pose: Pose) -> tuple[float, float, float, float]:
        """Field (s_lo, s_hi, n_lo, n_hi) covering the visible ground up to the plant distance (+ margin)."""
        p = self.field.params
        step = 16
        sel = np.zeros(self._gx.shape, bool)
        sel[::step, ::step] = True
        sel[[0, -1], :] = True
        sel[:, [0, -1]] = True
        sel &= self._valid & (self._dist <= p.max_plant_distance_m * 1.3)
        gx, gy = self._gx[sel], self._gy[sel]
        if len(gx) == 0:   # only sky in view
            s0, n0 = self.field.to_field(np.array([pose.x]), np.array([pose.y]))
            return float(s0[0]), float(s0[0]), float(n0[0]), float(n0[0])
        c, s = math.cos(pose.yaw), math.sin(pose.yaw)
        wx, wy = pose.x + c * gx - s * gy, pose.y + s * gx + c * gy
        fs, fn = self.field.to_field(wx, wy)
        m = 0.5   # plants rooted just outside the view still reach into it
        return float(fs.min() - m), float(fs.max() + m), float(fn.min() - m), float(fn.max() + m)

    def _row_pixels(self, k: int, pose: Pose, box: tuple[float, float, float, float]) -> np.ndarray | None:
        f = self.field
        s0, _ = f.to_field(np.array([pose.x]), np.array([pose.y]))
        # dense near the robot, sparser far away; along row 0 arc length
        d = np.concatenate([np.linspace(-3.0, 6.0, 181), np.geomspace(6.05, 120.0, 160)])
        s = float(s0[0]) + d
        if f.curved:
            lim = 0.95 * math.pi * abs(f.params.radius_m)
            s = s[np.abs(s) < lim]
        if f.params.row_end_s is not None:
            s = s[s <= f.params.row_end_s]
            if len(s) < 2:
                return None
        x, y = f.from_field(s, np.full(s.shape, k * f.params.row_spacing_m))
        u, v, depth = self._world_to_pixel(pose, x, y, self.label_height_m)
        return _clip_polyline(np.column_stack([u, v]), depth > 0.05, self.intr.width, self.intr.height)

    # -- shading stages ----------------------------------------------------------------------------
    def _soil(self, wx: np.ndarray, wy: np.ndarray) -> np.ndarray:
        h, w = wx.shape
        out = np.zeros((h, w, 3), np.float32)
        for lev_i, r0, r1, wgt in self._slabs:
            lev = self._levels[lev_i]
            size = lev.shape[0] - 4
            scale = 1.0 / (SOIL_TEXEL_M * (SOIL_TILE_PX / size))
            mx = np.mod(wx[r0:r1] * scale, size) + 1.5
            my = np.mod(wy[r0:r1] * scale, size) + 1.5
            sample = cv2.remap(lev, mx, my, cv2.INTER_LINEAR, borderMode=cv2.BORDER_REFLECT)
            out[r0:r1] += sample * wgt
        # large-scale patchiness (moisture, tilth): +-6 % sd
        size = self._macro.shape[0] - 4
        mx = np.mod(wx * 10.0, size) + 2.0
        my = np.mod(wy * 10.0, size) + 2.0
        macro = cv2.remap(self._macro, mx, my, cv2.INTER_LINEAR)
        out *= (1.0 + 0.06 * macro)[..., None]
        return out

    def _tramlines(self, img: np.ndarray, wx: np.ndarray, wy: np.ndarray) -> None:
        p = self.field.params
        s, n = self.field.to_field(wx, wy)
        period = p.tramline_every * p.row_spacing_m
        # tyre tracks 1.8 m apart, each 0.35 m wide, centred between rows
        off = np.mod(n - 0.5 * p.row_spacing_m, period)
        off = np.minimum(off, period - off)
        track = np.exp(-((np.abs(off - 0.9) / 0.17) ** 6))
        tread = 0.5 + 0.5 * np.sin(s * 2 * np.pi / 0.22)
        dark = track * (0.18 + 0.06 * tread * np.clip(1.5 - self._lod / 4, 0, 1))
        img *= (1.0 - np.nan_to_num(dark, nan=0.0))[..., None].astype(np.float32)

    def _plants(self, img: np.ndarray, shadow: np.ndarray, pose: Pose, box: tuple[float, float, float, float]) -> None:
        f, p = self.field, self.field.params
        crop = f.plants(math.floor(box[2] / p.row_spacing_m) - 1, math.ceil(box[3] / p.row_spacing_m) + 1,
                        box[0], box[1])
        weeds = f.weeds(box[0], box[1], box[2], box[3])
        allp = {k: np.concatenate([crop[k], weeds[k]]) for k in crop}
        if len(allp["x"]) == 0:
            return
        # cull by distance and by a generous image box around the projected centre
        u, v, depth = self._world_to_pixel(pose, allp["x"], allp["y"])
        w, h = self.intr.width, self.intr.height
        reach = 0.35 * p.plant_scale * self.intr.fx / np.maximum(depth, 1e-3)
        ok = (depth > 0.05) & (depth < p.max_plant_distance_m) & (u > -reach) & (u < w + reach) & (v > -reach) & (v < h + 2 * reach)
        allp = {k: a[ok] for k, a in allp.items()}
        if len(allp["x"]) == 0:
            return
        looks = [p.look, WEEDS["grass"], WEEDS["broadleaf"]]
        poly, normal, colour, pid = _leaves(allp, looks, p.plant_scale, f.seed)
        # ground shadow blobs under each plant, offset away from the sun
        az, el = math.radians(p.sun_azimuth_deg), math.radians(p.sun_elevation_deg)
        sun = np.array([math.cos(az) * math.cos(el), math.sin(az) * math.cos(el), math.sin(el)])
        self._plant_shadows(shadow, pose, poly, sun)
        shadow[:] = cv2.GaussianBlur(shadow, (0, 0), 1.2)
        img *= (1.0 - 0.35 * np.clip(shadow, 0, 1))[..., None]
        lam = np.clip(np.einsum("lhk,k->lh", normal, sun), 0, 1)
        shade = 0.45 + 0.85 * lam                              # (L, 2)
        m = poly.shape[2]
        uu, vv, dd = self._world_to_pixel(pose, poly[..., 0].ravel(), poly[..., 1].ravel(), poly[..., 2].ravel())
        uu = uu.reshape(-1, 2, m)
        vv = vv.reshape(-1, 2, m)
        dd = dd.reshape(-1, 2, m)
        good = np.isfinite(uu).all(axis=(1, 2)) & (dd > 0.02).all(axis=(1, 2))
        cen_depth = dd.mean(axis=(1, 2))
        order = np.argsort(-cen_depth)
        order = order[good[order]]
        span = np.hypot(np.ptp(uu, axis=(1, 2)), np.ptp(vv, axis=(1, 2)))
        looks_shine = np.array([lk.shine for lk in looks])[allp["kind"][pid]]
        shift = 3
        sc = float(1 << shift)
        pts_all = np.stack([uu, vv], axis=-1) * sc
        # leaves behind the camera are NaN here; they are never drawn (``good``), but cast them cleanly
        pts_all = np.clip(np.nan_to_num(pts_all, nan=0.0), -4 * w * sc, 4 * w * sc).astype(np.int32)
        sh = looks_shine[:, None] * np.array([0.5, -0.5])[None, :]
        cols = np.clip(colour[:, None, :] * (shade * (1.0 + sh))[..., None], 0, 255).tolist()   # (L, 2, 3)
        mids = np.clip(colour * shade.mean(axis=1, keepdims=True) * 1.15, 0, 255).tolist()
        for i in order[span[order] >= 0.6].tolist():
            cv2.fillPoly(img, [pts_all[i, 0]], cols[i][0], cv2.LINE_AA, shift)
            cv2.fillPoly(img, [pts_all[i, 1]], cols[i][1], cv2.LINE_AA, shift)
            if span[i] > 40:
                cv2.polylines(img, [pts_all[i, 0, :m]], False, mids[i], max(1, int(span[i] / 60)), cv2.LINE_AA, shift)

    def _plant_shadows(self, shadow: np.ndarray, pose: Pose, poly: np.ndarray, sun: np.ndarray) -> None:
        """Project every leaf onto the ground along the sun direction and paint it into ``shadow``."""
        if len(poly) == 0:
            return
        k = poly[..., 2] / sun[2]
        gx = poly[..., 0] - sun[0] * k
        gy = poly[..., 1] - sun[1] * k
        u, v, d = self._world_to_pixel(pose, gx.ravel(), gy.ravel())
        m = poly.shape[2]
        pts = np.stack([u.reshape(-1, 2, m), v.reshape(-1, 2, m)], axis=-1)
        ok = np.isfinite(pts).all(axis=(1, 2, 3)) & (d.reshape(-1, 2, m) > 0.02).all(axis=(1, 2))
        w = self.intr.width
        # leaves behind the camera project to inf / NaN: zeroed before the cast (they are not drawn, ``ok``)
        pts = (np.clip(np.nan_to_num(pts, nan=0.0, posinf=0.0, neginf=0.0), -4 * w, 4 * w) * 8).astype(np.int32)
        polys = [pts[i, hh] for i in np.nonzero(ok)[0] for hh in (0, 1)]
        for q in polys:
            cv2.fillPoly(shadow, [q], 1.0, cv2.LINE_AA, 3)

    def _far_rows(self, img: np.ndarray, wx: np.ndarray, wy: np.ndarray) -> None:
        """Beyond the plant distance: rows as green stripes whose width follows the pixel footprint."""
        p = self.field.params
        far = self._valid & (self._dist > p.max_plant_distance_m * 0.97)
        if not far.any():
            return
        rows = np.nonzero(far.any(axis=1))[0]
        r0, r1 = rows[0], rows[-1] + 1
        fs, n = self.field.to_field(wx[r0:r1], wy[r0:r1])
        off = np.abs(np.mod(n / p.row_spacing_m + 0.5, 1.0) - 0.5) * p.row_spacing_m
        if p.row_end_s is not None:
            off = np.where(fs <= p.row_end_s, off, np.inf)
        lat_fp = (self._dist[r0:r1] / self.intr.fx)
        half = 0.06 * p.plant_scale
        cover = np.clip((half - off) / np.maximum(lat_fp, 1e-4) + 0.5, 0, 1) * 0.8
        ramp = np.clip((self._dist[r0:r1] - p.max_plant_distance_m * 0.97) / (0.06 * p.max_plant_distance_m), 0, 1)
        a = (cover * ramp * far[r0:r1])[..., None]
        green = np.array(p.look.bgr_lo, np.float32) * 0.5 + np.array(p.look.bgr_hi, np.float32) * 0.5
        img[r0:r1] = img[r0:r1] * (1 - a) + green * 0.85 * a

    def _light(self, img: np.ndarray, pose: Pose) -> np.ndarray:
        p = self.field.params
        big = self._big_shadows(pose)
        if big is not None:
            k = p.shadow_strength * big
            img[..., 0] *= 1 - 0.75 * k          # shadows are lit by the blue sky: lose less blue
            img[..., 1] *= 1 - k
            img[..., 2] *= 1 - 1.05 * k
        # haze towards the horizon
        haze = 1.0 - np.exp(-np.where(self._valid, self._dist, 1e6) / 120.0)
        img += (np.array([200.0, 195.0, 190.0], np.float32) - img) * haze[..., None].astype(np.float32)
        img *= p.exposure
        return img

    def _big_shadows(self, pose: Pose) -> np.ndarray | None:
        p = self.field.params
        h, w = self.intr.height, self.intr.width
        mask = np.zeros((h, w), np.float32)
        drew = False
        rng_tag = _TAG_SHADOW
        if p.shadows > 0:
            s0, _ = self.field.to_field(np.array([pose.x]), np.array([pose.y]))
            for seg in range(int(math.floor((s0[0] - 10) / 10)), int(math.ceil((s0[0] + 30) / 10))):
                for i in range(p.shadows):
                    u = hash_uniform(self.field.seed, rng_tag, np.array([seg]), np.array([i]), 0)[0]
                    v = hash_uniform(self.field.seed, rng_tag, np.array([seg]), np.array([i]), 1)[0]
                    r = 0.6 + 2.5 * hash_uniform(self.field.seed, rng_tag, np.array([seg]), np.array([i]), 2)[0]
                    n_c = (v - 0.5) * 8.0
                    s_c = seg * 10 + u * 10
                    cx, cy = self.field.from_field(np.array([s_c]), np.array([n_c]))
                    blob = _blob(cx[0], cy[0], r, self.field.seed * 31 + seg * 7 + i)
                    drew |= self._fill_ground(mask, pose, blob)
        if p.robot_shadow:
            c, s = math.cos(pose.yaw), math.sin(pose.yaw)
            # the robot's (and its mast's) shadow thrown forward-left of the camera
            base = np.array([[0.3, -0.45], [1.0, -0.5], [2.2, -0.15], [3.6, 0.05], [3.8, 0.35], [2.4, 0.55],
                             [1.1, 0.55], [0.3, 0.5]])
            wxy = np.column_stack([pose.x + c * base[:, 0] - s * base[:, 1], pose.y + s * base[:, 0] + c * base[:, 1]])
            drew |= self._fill_ground(mask, pose, wxy)
        if not drew:
            return None
        return cv2.GaussianBlur(mask, (0, 0), 6.0)

    def _fill_ground(self, mask: np.ndarray, pose: Pose, wxy: np.ndarray) -> bool:
        # densify the outline so that edges crossing the image bottom project correctly
        pts = np.concatenate([np.linspace(wxy[i], wxy[(i + 1) % len(wxy)], 12, endpoint=False) for i in range(len(wxy))])
        u, v, d = self._world_to_pixel(pose, pts[:, 0], pts[:, 1])
        keep = d > 0.05
        if keep.sum() < 3:
            return False
        q = np.column_stack([u[keep], v[keep]])
        w = self.intr.width
        q = (np.clip(q, -4 * w, 4 * w) * 8).astype(np.int32)
        cv2.fillPoly(mask, [q], 1.0, cv2.LINE_AA, 3)
        return True

    def _sky(self, img: np.ndarray) -> None:
        n = self._sky_rows
        if n <= 0:
            return
        t = np.linspace(0, 1, n, dtype=np.float32)[:, None, None]
        top = np.array([215.0, 180.0, 150.0], np.float32)
        low = np.array([225.0, 215.0, 205.0], np.float32)
        img[:n] = (top * (1 - t) + low * t) * self.field.params.exposure

    def _sensor(self, img: np.ndarray, frame: int) -> np.ndarray:
        p = self.field.params
        img *= self._vignette[..., None]
        img = cv2.GaussianBlur(img, (0, 0), 0.8)        # lens + demosaicing softness
        if p.noise_sigma > 0:
            rng = np.random.default_rng([self.field.seed, 23, frame])
            noise = rng.standard_normal(img.shape[:2], dtype=np.float32) * p.noise_sigma
            img += noise[..., None]
        return np.clip(img + 0.5, 0, 255).astype(np.uint8)


def _blob(cx: float, cy: float, r: float, seed: int) -> np.ndarray:
    rng = np.random.default_rng([abs(seed), 5])
    a = np.linspace(0, 2 * np.pi, 24, endpoint=False)
    rr = r * (1 + 0.25 * np.cos(2 * a + rng.uniform(0, 6)) + 0.12 * np.cos(3 * a + rng.uniform(0, 6)))
    return np.column_stack([cx + rr * np.cos(a), cy + 0.6 * rr * np.sin(a)])


def _ms(t0: float) -> float:
    return (time.perf_counter() - t0) * 1000.0


def _clip_polyline(p: np.ndarray, ok: np.ndarray, w: int, h: int) -> np.ndarray | None:
    """Longest piece of the polyline ``p`` (N, 2) inside [0, w-1] x [0, h-1], ends cut at the border.

    Returns (K, 2) float32 ordered as ``p`` (near -> far) or None when under 10 px of it is inside.
    """
    x0, x1, y0, y1 = 0.0, w - 1.0, 0.0, h - 1.0
    inside = ok & np.isfinite(p).all(axis=1) & (p[:, 0] >= x0) & (p[:, 0] <= x1) & (p[:, 1] >= y0) & (p[:, 1] <= y1)
    if not inside.any():
        return None
    idx = np.nonzero(inside)[0]
    splits = np.nonzero(np.diff(idx) > 1)[0]
    runs = np.split(idx, splits + 1)
    best, best_len = None, 0.0
    for run in runs:
        seg = [p[i] for i in run]
        i0, i1 = run[0], run[-1]
        if i0 > 0 and ok[i0 - 1] and np.isfinite(p[i0 - 1]).all():
            seg.insert(0, _border_point(p[i0], p[i0 - 1], x0, x1, y0, y1))
        if i1 + 1 < len(p) and ok[i1 + 1] and np.isfinite(p[i1 + 1]).all():
            seg.append(_border_point(p[i1], p[i1 + 1], x0, x1, y0, y1))
        q = np.array(seg, np.float64)
        length = float(np.hypot(*np.diff(q, axis=0).T).sum()) if len(q) > 1 else 0.0
        if length > best_len:
            best, best_len = q, length
    if best is None or best_len < 10.0:
        return None
    simp = cv2.approxPolyDP(best.astype(np.float32)[:, None, :], 0.3, False)[:, 0, :]
    return simp.astype(np.float32)


def _border_point(a: np.ndarray, b: np.ndarray, x0: float, x1: float, y0: float, y1: float) -> np.ndarray:
    """Where the segment from inside point ``a`` to outside point ``b`` leaves the rectangle."""
    d = b - a
    t = 1.0
    for lo, hi, comp in ((x0, x1, 0), (y0, y1, 1)):
        if d[comp] > 0:
            t = min(t, (hi - a[comp]) / d[comp])
        elif d[comp] < 0:
            t = min(t, (lo - a[comp]) / d[comp])
    return a + max(0.0, t) * d


def _line_fit(pts: np.ndarray, h: int) -> tuple[float, float]:
    """(angle from vertical, deg, + = far end right; x at y = h - 1) of a least-squares x = a*y + b fit."""
    y, x = pts[:, 1].astype(np.float64), pts[:, 0].astype(np.float64)
    if np.ptp(y) < 1e-6:
        return (90.0 if pts[-1, 0] > pts[0, 0] else -90.0), float(x.mean())
    # weight points by the polyline length they stand for (simplified polylines are uneven)
    seg = np.hypot(*np.diff(pts, axis=0).T)
    wgt = np.concatenate([[0], seg]) + np.concatenate([seg, [0]]) + 1e-6
    a, b = np.polyfit(y, x, 1, w=np.sqrt(wgt))
    return math.degrees(math.atan(-a)), float(a * (h - 1) + b)


def row_mask(truth: FrameTruth, thickness_px: int | None = None) -> np.ndarray:
    """(H, W) uint8 0/255 mask of the rows' centrelines, CRDLD-label-like (~7 px at 512 px wide)."""
    w, h = truth.image_size
    t = thickness_px or max(2, int(round(7 * w / 512 * 0.55)))
    mask = np.zeros((h, w), np.uint8)
    for r in truth.rows:
        cv2.polylines(mask, [np.round(r.points * 8).astype(np.int32)], False, 255, t, cv2.LINE_8, 3)
    return mask


# ---------------------------------------------------------------------------------------------
# fixtures: edge-fixtures
# ---------------------------------------------------------------------------------------------

def _fixture_segments() -> list[tuple[str, FieldParams, float]]:
    """The key-frame drive's fields: (segment name, field, share of the frames)."""
    return [
        ("straight", FieldParams(), 0.3),
        ("weeds_shadows", FieldParams(weeds_per_m2=6.0, shadows=2, robot_shadow=True, gap_prob=0.15,
                                      plant_scale=1.25, sun_azimuth_deg=200.0, sun_elevation_deg=25.0), 0.2),
        ("curved_left", FieldParams(radius_m=20.0, plant_scale=0.9, tramline_every=12), 0.15),
        ("curved_right", FieldParams(radius_m=-30.0, stones=1.6, exposure=1.15, soil_bgr=(100, 110, 125)), 0.15),
        ("young_sparse", FieldParams(plant_scale=0.6, missing_prob=0.15, gap_prob=0.2, exposure=0.85,
                                     sun_elevation_deg=55.0), 0.1),
        ("lettuce", FieldParams(crop="lettuce", row_spacing_m=0.45, plant_pitch_m=0.3, plant_scale=0.8), 0.05),
        ("maize", FieldParams(crop="maize", row_spacing_m=0.75, plant_pitch_m=0.15, plant_scale=0.6), 0.05),
    ]


def _fixture_plan(frames: int, seed: int) -> list[tuple[str, FieldParams, Pose]]:
    """A short drive of ``frames`` poses over a few fields: (segment name, field, pose)."""
    rng = np.random.default_rng([seed, 3])
    segs = _fixture_segments()
    counts = np.floor(np.array([w for *_, w in segs]) * frames).astype(int)
    counts[0] += frames - counts.sum()
    plan = []
    for (name, params, _), n in zip(segs, counts, strict=True):
        if n <= 0:
            continue
        phase = rng.uniform(0, 2 * np.pi, 2)
        for i in range(n):
            s = 1.5 + 0.35 * i                                          # metres driven in this field
            heading_err = math.radians(9.0) * math.sin(2 * math.pi * 0.06 * i + phase[0])
            lateral = 0.13 * params.row_spacing_m / 0.5 * math.sin(2 * math.pi * 0.045 * i + phase[1])
            plan.append((name, params, _pose_on_field(params, s, lateral, heading_err)))
    return plan


#: ``edge-fixtures --stream``: the fields of the camera-rate drive (a subset of the key-frame drive's)
STREAM_SEGMENTS = ("straight", "weeds_shadows", "curved_left", "young_sparse")


def _stream_plan(frames: int, seed: int, fps: float, speed_m_s: float) -> list[tuple[str, FieldParams, Pose]]:
    """A drive at camera rate: ``frames`` poses split evenly over ``STREAM_SEGMENTS``, consecutive
    poses ``speed_m_s / fps`` m apart while the robot steers as a row follower does (heading error
    +-3 deg over 4 s, lateral offset +-3 cm over 5 s): what a camera on a moving robot sees, frame
    after frame (the key-frame drive jumps 0.35 m and up to 3.4 deg between frames)."""
    rng = np.random.default_rng([seed, 4])
    fields = {name: params for name, params, _ in _fixture_segments()}
    per = max(1, frames // len(STREAM_SEGMENTS))
    plan = []
    for j, name in enumerate(STREAM_SEGMENTS):
        n = per + (frames - per * len(STREAM_SEGMENTS) if j == 0 else 0)
        params = fields[name]
        phase = rng.uniform(0, 2 * np.pi, 2)
        for i in range(n):
            t = i / fps
            s = 1.5 + speed_m_s * t
            heading_err = math.radians(3.0) * math.sin(2 * math.pi * t / 4.0 + phase[0])
            lateral = 0.03 * params.row_spacing_m / 0.5 * math.sin(2 * math.pi * t / 5.0 + phase[1])
            plan.append((name, params, _pose_on_field(params, s, lateral, heading_err)))
    return plan


def _pose_on_field(params: FieldParams, s: float, lateral_m: float, heading_err: float) -> Pose:
    """Robot pose at arc length s along row 0 with the row ``lateral_m`` to its left, heading error ``heading_err``."""
    f = Field(params)
    x, y = f.from_field(np.array([s]), np.array([-lateral_m]))
    return Pose(float(x[0]), float(y[0]), float(f.direction(s)) - heading_err)


def generate_fixtures(out: Path, frames: int = 40, seed: int = 0, width: int = 1280, height: int = 720,
                      quality: int = 75, mount: CameraMount | None = None, stream_fps: float | None = None,
                      speed_m_s: float = 1.0) -> dict:
    """Render the fixture drive into ``out``/frames/*.jpg and ``out``/ground_truth.json; returns the JSON.

    ``stream_fps``: the camera-rate drive (``_stream_plan``: frames ``speed_m_s / stream_fps`` m
    apart) instead of the key-frame one."""
    mount = mount or CRDLD_MOUNT
    intr = d435i_intrinsics(width, height)
    out = Path(out)
    fdir = out / "frames"
    try:
        fdir.mkdir(parents=True, exist_ok=True)
    except OSError as e:
        raise RenderError(f"{fdir}: cannot create the output folder: {e}") from None
    for old in fdir.glob("*.jpg"):
        old.unlink()
    plan = _fixture_plan(frames, seed) if stream_fps is None else _stream_plan(frames, seed, stream_fps, speed_m_s)
    renderers: dict[str, FieldRenderer] = {}
    entries = []
    times = []
    for i, (name, params, pose) in enumerate(plan):
        if name not in renderers:
            renderers[name] = FieldRenderer(Field(params, seed=seed * 1000 + len(renderers)), intr, mount)
        r = renderers[name].render(pose, frame=i)
        times.append(r.timings_ms["total"])
        fname = f"{i:06d}.jpg"
        if not cv2.imwrite(str(fdir / fname), r.bgr, [cv2.IMWRITE_JPEG_QUALITY, quality]):
            raise RenderError(f"{fdir / fname}: cannot write the JPEG")
        e = {"file": f"frames/{fname}", "segment": name, "field_seed": renderers[name].field.seed}
        e.update(r.truth.to_json())
        e["field"] = params.model_dump(mode="json")
        entries.append(e)
    gt = {
        "format": "croprow-fixtures/1",
        "generator": (f"edge-fixtures --out {out} --frames {frames} --seed {seed}"
                      + ("" if (width, height) == (1280, 720) else f" --width {width} --height {height}")
                      + ("" if quality == 75 else f" --quality {quality}")
                      + ("" if stream_fps is None else f" --stream --fps {stream_fps:g} --speed {speed_m_s:g}")),
        "seed": seed,
        "image_size": [width, height],
        "intrinsics": {"width": intr.width, "height": intr.height, "fx": intr.fx, "fy": intr.fy,
                       "cx": intr.cx, "cy": intr.cy},
        "mount": mount.model_dump(mode="json"),
        "conventions": {
            "points": "image px [x right, y down], near -> far (y decreasing), clipped to the image",
            "angle_deg": "from vertical, + = far end right of near end (straight-line fit of the polyline)",
            "heading_deg": "followed row direction relative to the robot heading, + = CCW (row turns left)",
            "lateral_offset_m": "perpendicular distance robot -> row, + = row to the robot's left",
            "followed_row": "index of the row nearest the robot (rows: index + = further left in the field)",
        },
        "render_ms_mean": round(float(np.mean(times)), 1),
        "frames": entries,
    }
    if stream_fps is not None:  # the key-frame drive's JSON stays as it was
        gt["stream"] = {"fps": stream_fps, "speed_m_s": speed_m_s, "step_m": speed_m_s / stream_fps}
    (out / "ground_truth.json").write_text(json.dumps(gt, indent=1))
    return gt


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(prog="edge-fixtures", description="Render synthetic field frames with ground truth.")
    ap.add_argument("--out", type=Path, required=True, help="output folder (frames/ and ground_truth.json)")
    ap.add_argument("--frames", type=int, default=40)
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--width", type=int, default=1280)
    ap.add_argument("--height", type=int, default=720)
    ap.add_argument("--quality", type=int, default=75, help="JPEG quality")
    ap.add_argument("--stream", action="store_true",
                    help="a drive at camera rate (frames --speed / --fps m apart) instead of key frames 0.35 m apart")
    ap.add_argument("--fps", type=float, default=15.0, help="--stream: camera frame rate, Hz")
    ap.add_argument("--speed", type=float, default=1.0, help="--stream: forward speed, m/s")
    args = ap.parse_args(argv)
    if args.frames <= 0:
        print("edge-fixtures: --frames must be positive", file=sys.stderr)
        return 2
    if args.stream and not (0 < args.fps <= 120 and 0 < args.speed <= 5):
        print("edge-fixtures: --fps must be in (0, 120] and --speed in (0, 5] m/s", file=sys.stderr)
        return 2
    try:
        gt = generate_fixtures(args.out, args.frames, args.seed, args.width, args.height, args.quality,
                               stream_fps=args.fps if args.stream else None, speed_m_s=args.speed)
    except (RenderError, ValidationError) as e:
        print(f"edge-fixtures: {e}", file=sys.stderr)
        return 2
    print(f"edge-fixtures: wrote {len(gt['frames'])} frames to {args.out} (mean render {gt['render_ms_mean']} ms/frame)")
    return 0


if __name__ == "__main__":
    sys.exit(main())
