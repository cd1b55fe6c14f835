"""Rows -> tracked row, heading error, lateral offset and a yaw-rate command.

Tracked target (``SteeringConfig.track``)
    ``centre_row``: the row whose bottom end (``Row.x_bottom``) is nearest the image centre is
    taken; then, with ``follow_own_row``, that row is kept from frame to frame. Each row has a
    cross position: its ground lateral offset (m) with a ground model, else its ``x_bottom`` (px;
    along one image row, equally spaced parallel ground rows are equally spaced pixels). The row
    spacing is measured from adjacent rows (running median). A row within ``row_match_frac`` of a
    spacing from the own row's last position is the own row. When none is (a gap in the row, a
    missed detection) but a row sits 1 or 2 spacings away, the own row is inferred from it: on
    the ground, the parallel line that many spacings across; image only, that many spacings
    along the bottom at the own row's last angle. The estimate is then ``degraded`` with a
    reason. After ``infer_max_s`` of inference, with no row where the own row or a neighbour
    should be, or once the own row is farther than ``max_own_offset_frac`` of a spacing from the
    robot (it is nearer another row), the nearest row is taken again.
    ``centre_lane``: the lane between the nearest row left of the centre and the nearest row
    right of it (their midline); with only one side seen it falls back to the nearest row.

Errors
    Image: ``heading_error_deg`` is the target's angle from vertical, degrees, + = its far
    end lies to the RIGHT of its near end (the row convention); ``lateral_offset_px`` is the
    target's x at the image bottom minus the image centre, px, + = target right of centre.
    Ground (when intrinsics and the mount are known): the near half of each target row is
    projected to the ground plane (robot frame: x forward, y left, metres) and fitted with a
    straight line (``edge.camera.row_to_ground_line``): ``heading_error_rad`` is its direction
    (+ = CCW of the robot heading, i.e. the row turns left), ``lateral_offset_m`` its signed
    distance from the point under the camera (+ = row to the robot's left); a lane averages
    its two rows.

Controller (ROS convention: + yaw rate = turn left)
    With a ground model:  ``yaw = g * (k_heading * heading_error_rad + k_lateral * lateral_offset_m)``,
    ``g = speed_m_s / gain_ref_speed_m_s`` (1 when that is 0), the errors latency-compensated.
    Image only:           ``yaw = -k_heading * radians(heading_error_deg)
                                 - k_lateral_image * lateral_offset_px / (width / 2)``
    (the image errors have the opposite sign to the ground ones), clipped to ``±max_yaw_rate``.
    Both errors are smoothed by an EMA (weight ``smoothing`` on the previous value) that is
    reset when no rows are seen and when the target jumps by more than
    ``reset_jump_frac`` of the image width (e.g. the nearest row switches).

Latency compensation (ground model, ``latency_compensation``; ``edge.motion``)
    A frame's command acts ``horizon = age_s + actuation_delay_s`` after the frame was taken
    (``age_s``: the frame's age when its command goes out, from the caller; clipped to
    ``max_horizon_s``), and the robot keeps moving under its earlier commands meanwhile. Each
    command is logged with the time it takes effect (stamp + horizon); the smoothed ground
    estimate of the previous frame is carried to this frame's stamp along the logged motion before
    it is blended (the EMA then lags the measurement noise only, not the robot's own turning), and
    the yaw command is computed from the estimate carried on to stamp + horizon.
    ``heading_error_rad``/``lateral_offset_m`` stay the (smoothed) values at the frame's stamp;
    ``horizon_s`` says how far the command looked ahead. Image-only errors are not compensated.

Safety
    No rows -> status ``no_rows``, yaw rate 0 at once (never delayed by smoothing); once no
    rows have been seen for ``stop_after_s`` (or none since start) the estimate carries
    ``stop=True`` (linear speed 0, yaw rate 0) and ``reason`` says why. ``no_camera`` always
    stops. Once the row end is confirmed and nearer than ``end_of_row.hold_course_m`` (or
    passed), a frame with rows keeps the yaw rate of the commands before that point (their
    median over ``HOLD_WINDOW_S``; rows that short give no heading, and the model draws them on
    into the headland); no rows still means yaw 0.
"""

from __future__ import annotations

import dataclasses
import math
from collections import deque
from dataclasses import dataclass
from typing import TYPE_CHECKING, Any

import numpy as np

from edge.config import SteeringConfig
from edge.end_of_row import EndOfRow, EndOfRowStatus
from edge.motion import CommandLog, move_line
from edge.row_ends import RowEnd, field_end

if TYPE_CHECKING:
    from edge.config import CameraMount
    from edge.rows import Row
    from edge.types import Intrinsics

STATUSES = ("tracking", "degraded", "no_rows", "no_camera")
HOLD_WINDOW_S = 2.0
"""Near the row end the held yaw rate is the median of the commands of this many seconds before (the
last ones already see the row shorten: on a 30 m curve they were up to 3x the curve's yaw rate)."""


@dataclass
class SteeringEstimate:
    """One steering output. Angles: image degrees / ground radians; offsets: px / metres."""

    status: str                      # 'tracking' | 'degraded' | 'no_rows' | 'no_camera'
    reason: str
    confidence: float                # 0..1
    heading_error_deg: float | None  # image, + = target's far end right of its near end
    lateral_offset_px: float | None  # image, + = target right of the image centre (at the bottom)
    heading_error_rad: float | None  # ground, + = row direction CCW of the robot heading
    lateral_offset_m: float | None   # ground, + = row to the robot's left
    yaw_rate: float                  # rad/s, + = turn left (ROS)
    tracked: str                     # 'row' | 'lane' | 'none'
    rows_seen: int
    stop: bool = False               # True: command a stop (linear speed 0, yaw rate 0)
    linear_speed: float = 0.0        # m/s the command carries (0 when stopped)
    stamp_ns: int = 0
    target_x_bottom: float | None = None  # px, where the tracked target meets the image bottom
    target_rows: tuple = dataclasses.field(default=(), repr=False, compare=False)  # the Row(s) tracked, frame px
    row_end_state: str = "in_row"    # 'in_row' | 'approaching_end' | 'end_of_row' (edge.end_of_row)
    distance_to_row_end_m: float | None = None  # m from the point under the camera to the last plant, + = ahead
    row_end_confidence: float = 0.0  # 0..1
    row_end_source: str = "none"     # 'image' | 'depth' | 'dead_reckoning' | 'none'
    reentry: tuple[float, float, float] | None = None  # next row's entry (x m, y m, heading rad), robot frame
    horizon_s: float = 0.0           # s the ground estimate was carried forward for the command (latency compensation)

    def to_dict(self) -> dict[str, Any]:
        return dataclasses.asdict(self)


def _near_points(row: Row, height: int, n: int = 12) -> np.ndarray:
    """(n, 2) image points on the row over its near (lower) half, px."""
    ys_row = row.points[:, 1]
    y_far, y_near = float(np.min(ys_row)), float(np.max(ys_row))
    y_near = max(y_near, height - 1.0)  # x_at extrapolates to the bottom
    y_mid = y_far + 0.5 * (y_near - y_far)
    ys = np.linspace(y_near, y_mid, n)
    return np.stack([np.asarray(row.x_at(ys), np.float64), ys], axis=1)


def _intrinsics_at(intr: Intrinsics, w: int, h: int) -> Intrinsics:
    """The intrinsics rescaled to a (w, h) image (pixel-centre convention)."""
    if (intr.width, intr.height) == (w, h):
        return intr
    sx, sy = w / intr.width, h / intr.height
    return type(intr)(width=w, height=h, fx=intr.fx * sx, fy=intr.fy * sy,
                      cx=(intr.cx + 0.5) * sx - 0.5, cy=(intr.cy + 0.5) * sy - 0.5)


def _row_from_points(pts: np.ndarray, like: Row, height: int) -> Row | None:
    """A Row through image points (K, 2) px, ordered near -> far; None with fewer than 2 usable points."""
    pts = pts[np.isfinite(pts).all(axis=1)]
    if len(pts) < 2 or float(np.ptp(pts[:, 1])) < 1.0:
        return None
    pts = pts[np.argsort(-pts[:, 1], kind="stable")]
    b = float(np.polyfit(pts[:, 1], pts[:, 0], 1)[0])  # dx/dy; far end right <=> b < 0
    r = dataclasses.replace(like, points=pts.astype(np.float32), angle_deg=math.degrees(math.atan(-b)),
                            x_bottom=0.0, support_px=0.0)
    return dataclasses.replace(r, x_bottom=float(r.x_at(height - 1.0)))


def parallel_row(row: Row, offset_m: float, intr: Intrinsics, mount: CameraMount, height: int,
                 max_range_m: float = 15.0) -> Row | None:
    """The image of the ground curve parallel to ``row`` at ``offset_m`` metres to its left (+) or right (-).

    The row's points (and its extension to the image bottom) are projected to the ground (robot
    frame, flat ground), moved ``offset_m`` along the left normal of the row's local direction,
    and projected back. Points beyond ``max_range_m`` or above the horizon are dropped. Returns
    None when fewer than two points remain.
    """
    from edge import camera

    pts = row.points.astype(np.float64)
    if pts[0, 1] < height - 1.0:  # extend to the image bottom, where the steering looks
        pts = np.vstack([[float(row.x_at(height - 1.0)), height - 1.0], pts])
    g = camera.pixel_to_ground(pts, intr, mount)
    g = g[np.isfinite(g).all(axis=1) & (g[:, 0] > 0) & (g[:, 0] <= max_range_m)]
    if len(g) < 2:
        return None
    t = np.gradient(g, axis=0)
    t /= np.maximum(np.linalg.norm(t, axis=1, keepdims=True), 1e-12)
    shifted = g + offset_m * np.stack([-t[:, 1], t[:, 0]], axis=1)  # left normal of the direction
    return _row_from_points(camera.ground_to_pixel(shifted, intr, mount), row, height)


class SteeringEstimator:
    """Stateful rows -> SteeringEstimate (EMA smoothing, stop timer). One per camera stream."""

    def __init__(self, cfg: SteeringConfig | None = None) -> None:
        self.cfg = cfg or SteeringConfig()
        self._ema: dict[str, float] | None = None
        self._last_rows_ns: int | None = None
        self._last_target_x: float | None = None
        self._unit: str | None = None              # 'm' (ground) or 'px' (image) cross positions
        self._own: float | None = None             # the own row's last cross position, + = right
        self._own_angle: float | None = None       # its last image angle, deg
        self._spacing: float | None = None         # row spacing in that unit
        self._spacing_misses = 0
        self._inferred_since: int | None = None    # stamp_ns of the first frame inferring the own row
        self._ema_t: float | None = None           # s, the stamp the ground EMA refers to
        self._cmds = CommandLog()                  # commands sent, by the time they take effect
        self._horizon = 0.0                        # s, this frame's look-ahead
        self._recent_yaw: deque[tuple[float, float]] = deque(maxlen=256)  # (stamp s, yaw rad/s) of row-following commands
        self._held_yaw: float | None = None        # rad/s, held near the row end (end_of_row.hold_course_m)
        self.end_of_row = EndOfRow(self.cfg.end_of_row)

    def reset(self) -> None:
        """Forget everything learnt from earlier frames (a new stream or an unrelated image)."""
        self._forget_target()
        self._cmds.clear()
        self._recent_yaw.clear()
        self._held_yaw = None
        self.end_of_row.reset()
        self._unit = self._spacing = None
        self._spacing_misses = 0

    def _forget_target(self) -> None:
        self._ema = None
        self._last_target_x = None
        self._own = self._own_angle = None
        self._inferred_since = None

    # -- target selection -------------------------------------------------------------------
    def _select(self, rows: list[Row], pos: np.ndarray, unit: str, width: int, height: int,
                intr: Intrinsics | None, stamp_ns: int) -> tuple[str, list[Row], str, bool]:
        """(kind, target rows, reason, inferred) for this frame; updates the own-row state."""
        cfg = self.cfg
        cx = (width - 1) / 2.0
        if cfg.track == "centre_lane":
            left = [r for r in rows if r.x_bottom <= cx]
            right = [r for r in rows if r.x_bottom > cx]
            if left and right:
                return "lane", [max(left, key=lambda r: r.x_bottom), min(right, key=lambda r: r.x_bottom)], "", False
            nearest = min(rows, key=lambda r: abs(r.x_bottom - cx))
            side = "right" if left else "left"
            return "row", [nearest], f"no row on the {side} of the lane; tracking the nearest row", False
        i, k, reason = self._follow(pos, unit, cx, stamp_ns)
        target = rows[i]
        if k != 0:
            try:
                target = self._inferred_row(rows[i], k * float(self._spacing), unit, height, intr)
            except (ValueError, ArithmeticError, np.linalg.LinAlgError):
                target = None
            if target is None:  # the neighbour does not reach the ground: take the nearest row again
                self._forget_target()
                i, k, reason = self._nearest(pos, unit, cx), 0, "own row lost; following the nearest row"
                target = rows[i]
        self._own = float(pos[i] - k * (self._spacing or 0.0))
        self._own_angle = target.angle_deg
        if k == 0:
            self._inferred_since = None
        elif self._inferred_since is None:
            self._inferred_since = stamp_ns
        return "row", [target], reason, k != 0

    @staticmethod
    def _robot(unit: str, cx: float) -> float:
        """The robot's cross position: ground lateral 0 (m), or the image centre column (px)."""
        return 0.0 if unit == "m" else cx

    @classmethod
    def _nearest(cls, pos: np.ndarray, unit: str, cx: float) -> int:
        """Index of the row nearest the robot."""
        return int(np.argmin(np.abs(pos - cls._robot(unit, cx))))

    def _inferred_row(self, neighbour: Row, offset: float, unit: str, height: int,
                      intr: Intrinsics | None) -> Row | None:
        """The unseen own row, ``offset`` (m or px, + = left) from ``neighbour``: the parallel ground
        curve, or (image only) the line through the shifted bottom point at the own row's last angle."""
        if unit == "m" and intr is not None:
            return parallel_row(neighbour, offset, intr, self.cfg.mount, height)
        x_b = neighbour.x_bottom - offset
        angle = self._own_angle if self._own_angle is not None else neighbour.angle_deg
        ys = np.array([height - 1.0, 0.5 * (height - 1.0)])
        xs = x_b + math.tan(math.radians(angle)) * (ys[0] - ys)  # far end right for angle > 0
        return _row_from_points(np.stack([xs, ys], axis=1), neighbour, height)

    def _identify(self, pos: np.ndarray, unit: str, cx: float, stamp_ns: int) -> tuple[int, int, str, bool]:
        """The own row by continuity: (row index i, k, reason) as ``_follow``, and whether it is the own
        row kept from earlier frames (False: the nearest row, taken afresh)."""
        cfg = self.cfg
        nearest = self._nearest(pos, unit, cx)
        self._measure_spacing(pos, unit)
        if not cfg.follow_own_row or self._own is None or self._spacing is None:
            return nearest, 0, "", False
        s, pred = self._spacing, self._own
        tol = cfg.row_match_frac * s
        d = np.abs(pos - pred)
        j = int(np.argmin(d))
        if d[j] <= tol:
            return j, 0, "", True
        if self._inferred_since is not None and (stamp_ns - self._inferred_since) / 1e9 > cfg.infer_max_s:
            self._forget_target()
            return nearest, 0, f"own row unseen for over {cfg.infer_max_s:g} s; following the nearest row", False
        best: tuple[int, int, float] | None = None
        for k in (1, -1, 2, -2):
            r = np.abs(pos - (pred + k * s))
            i = int(np.argmin(r))
            if r[i] <= tol and (best is None or (abs(k), r[i]) < (abs(best[1]), best[2])):
                best = (i, k, float(r[i]))
        if best is None:
            self._forget_target()
            return nearest, 0, "own row lost; following the nearest row", False
        i, k, _ = best
        side = "right" if k > 0 else "left"
        return i, k, f"own row unseen; inferred from the row {abs(k)} spacing{'s' if abs(k) > 1 else ''} to its {side}", True

    def _follow(self, pos: np.ndarray, unit: str, cx: float, stamp_ns: int) -> tuple[int, int, str]:
        """(row index i, k, reason): the own row lies k spacings left (+) / right (-) of row i (k = 0: it is row i)."""
        i, k, reason, kept = self._identify(pos, unit, cx, stamp_ns)
        s = self._spacing
        if kept and s is not None and abs(pos[i] - k * s - self._robot(unit, cx)) > self.cfg.max_own_offset_frac * s:
            self._forget_target()
            return (self._nearest(pos, unit, cx), 0,
                    f"own row over {self.cfg.max_own_offset_frac:g} spacing away; following the nearest row")
        return i, k, reason

    def _measure_spacing(self, pos: np.ndarray, unit: str) -> None:
        """Running row spacing from adjacent cross positions (frames with at least 3 rows seed it)."""
        if unit != self._unit:
            self._forget_target()
            self._unit, self._spacing, self._spacing_misses = unit, None, 0
        gaps = np.diff(np.sort(pos))
        gaps = gaps[gaps > 1e-6]
        s = self._spacing
        if s is not None:
            ok = gaps[np.abs(gaps - s) <= self.cfg.row_match_frac * s]
            if ok.size:
                self._spacing, self._spacing_misses = 0.9 * s + 0.1 * float(np.median(ok)), 0
                return
            self._spacing_misses += 1
            if self._spacing_misses < 30:
                return
        if gaps.size >= 2:
            self._spacing, self._spacing_misses = float(np.median(gaps)), 0

    # -- ground geometry ----------------------------------------------------------------------
    def _fit(self, row: Row, intr: Intrinsics, height: int) -> tuple[float, float] | None:
        """(heading_rad, lateral_m) of the row's near half on the ground, or None."""
        from edge import camera

        try:
            g = camera.row_to_ground_line(_near_points(row, height), intr, self.cfg.mount)
        except (camera.CameraError, ValueError, ArithmeticError):
            return None
        return g.heading_rad, g.lateral_offset_m

    def _ground(self, targets: list[Row], rows: list[Row], fits: list[tuple[float, float] | None],
                intr: Intrinsics, height: int) -> tuple[float, float, float] | None:
        """(heading_rad, lateral_m, agreement 0..1) of the targets on the ground, or None if not projectable.
        ``fits``: the ground fits of all ``rows`` seen (reused for seen targets; their heading spread is
        the agreement); an inferred target is fitted here."""
        seen = {id(r): f for r, f in zip(rows, fits, strict=True)}
        tf = [seen[id(r)] if id(r) in seen else self._fit(r, intr, height) for r in targets]
        if any(f is None for f in tf):
            return None
        heading = float(np.mean([f[0] for f in tf]))
        lateral = float(np.mean([f[1] for f in tf]))
        others = [f for f in fits if f is not None]
        agreement = 1.0
        if len(others) >= 2:
            spread = float(np.std([f[0] for f in others]))
            agreement = math.exp(-((spread / math.radians(10.0)) ** 2))
        return heading, lateral, agreement

    # -- main entry -----------------------------------------------------------------------------
    def update(self, rows: list[Row], image_size: tuple[int, int], intrinsics: Intrinsics | None = None,
               stamp_ns: int = 0, note: str = "", degraded: bool = False,
               row_ends: list[RowEnd | None] | None = None, age_s: float | None = None) -> SteeringEstimate:
        """Steering for one frame, with its end-of-row state (``edge.end_of_row``).

        rows : rows in frame px (any order; rows with a non-finite angle or x_bottom are ignored).
        image_size : (width, height), px.
        intrinsics : camera intrinsics for the ground model (None: image errors only).
        stamp_ns : frame capture time, ns (drives the stop timer).
        note : why the frame is doubtful (image quality), added to the reason.
        degraded : the frame is usable but doubtful: the status is at best ``degraded``.
        row_ends : ``edge.row_ends.find_row_ends`` of ``rows`` (same order), or None: no end is looked for
            this frame (the end-of-row state then runs on the commanded speed alone).
        age_s : the frame's age when this command goes out (capture to publish), s; None: 0. With
            ``actuation_delay_s`` it sets the latency compensation's horizon.
        """
        cfg = self.cfg
        age = float(age_s) if age_s is not None and math.isfinite(age_s) and age_s > 0 else 0.0
        self._horizon = min(age + cfg.actuation_delay_s, cfg.max_horizon_s) if cfg.latency_compensation else 0.0
        est = self._update(rows, image_size, intrinsics, stamp_ns, note, degraded, row_ends)
        v, w = (0.0, 0.0) if est.stop else (est.linear_speed, est.yaw_rate)
        if self._held_yaw is None and est.status in ("tracking", "degraded") and not est.stop:
            self._recent_yaw.append((stamp_ns / 1e9, w))
        self.end_of_row.commanded(v, w)
        self._cmds.add(stamp_ns / 1e9 + self._horizon, v, w)
        return est

    def _with_end(self, est: SteeringEstimate, eor: EndOfRowStatus) -> SteeringEstimate:
        """The estimate with the end-of-row state; its stop (or its hold course with no rows) applied."""
        est.row_end_state, est.distance_to_row_end_m = eor.state, eor.distance_m
        est.row_end_confidence, est.row_end_source, est.reentry = eor.confidence, eor.source, eor.reentry
        if eor.state != "in_row" and eor.reason:
            est.reason = "; ".join(x for x in (eor.reason, est.reason) if x)
        hold = self.cfg.end_of_row.hold_course_m
        near = eor.state != "in_row" and eor.distance_m is not None and eor.distance_m < hold
        if near and est.status in ("tracking", "degraded") and not eor.stop:
            if self._held_yaw is None:  # the commands before the hold, from rows still long enough
                t = est.stamp_ns / 1e9
                recent = [w for ts, w in self._recent_yaw if t - HOLD_WINDOW_S <= ts < t]
                self._held_yaw = float(np.median(recent)) if recent else 0.0
            est.yaw_rate = self._held_yaw
            est.reason = "; ".join(x for x in (f"row end {eor.distance_m:.2f} m ahead (under {hold:g} m): "
                                               "yaw rate held", est.reason) if x)
        elif not near:
            self._held_yaw = None
        if eor.stop:
            est.stop, est.linear_speed, est.yaw_rate = True, 0.0, 0.0
        return est

    def _update(self, rows: list[Row], image_size: tuple[int, int], intrinsics: Intrinsics | None,
                stamp_ns: int, note: str, degraded: bool, row_ends: list[RowEnd | None] | None) -> SteeringEstimate:
        cfg = self.cfg
        w, h = int(image_size[0]), int(image_size[1])
        keep = [i for i, r in enumerate(rows) if math.isfinite(r.x_bottom) and math.isfinite(r.angle_deg)]
        if row_ends is not None and len(row_ends) == len(rows):
            row_ends = [row_ends[i] for i in keep]
        else:
            row_ends = None
        rows = [rows[i] for i in keep]
        if not rows:
            eor = self.end_of_row.update(None, 0, stamp_ns)
            # hold the course past the row end only on frames fit to look at (not gated to no rows:
            # a note without ``degraded`` is the quality gate's no_rows verdict)
            unfit = bool(note) and not degraded
            hold = eor.hold_course and eor.state != "in_row" and not unfit
            return self._with_end(self._no_rows(stamp_ns, note, hold=hold), eor)
        self._last_rows_ns = stamp_ns
        intr = _intrinsics_at(intrinsics, w, h) if intrinsics is not None else None
        fits = [self._fit(r, intr, h) for r in rows] if intr is not None else None
        if fits is not None and any(f is not None for f in fits):  # rows not on the ground cannot be the target
            cands = [r for r, f in zip(rows, fits, strict=True) if f is not None]
            pos, unit = -np.array([f[1] for f in fits if f is not None]), "m"  # + = right, as x_bottom
        else:
            cands, pos, unit = rows, np.array([r.x_bottom for r in rows]), "px"
        kind, targets, reason, inferred = self._select(cands, pos, unit, w, h, intr, stamp_ns)
        angle = float(np.mean([r.angle_deg for r in targets]))
        x_bottom = float(np.mean([r.x_bottom for r in targets]))
        offset_px = x_bottom - (w - 1) / 2.0
        if self._last_target_x is not None and abs(x_bottom - self._last_target_x) > cfg.reset_jump_frac * w:
            self._ema = None  # the target switched rows: do not blend two different rows
        self._last_target_x = x_bottom

        ground = self._ground(targets, rows, fits, intr, h) if intr is not None else None
        agreement = ground[2] if ground is not None else 1.0
        count_factor = min(1.0, 0.6 + 0.2 * len(rows))
        conf = float(np.mean([r.confidence for r in targets])) * count_factor * agreement
        if reason:
            conf *= 0.8
        conf = float(np.clip(conf, 0.0, 1.0))

        raw = {"deg": angle, "px": offset_px}
        if ground is not None:
            raw["rad"], raw["m"] = ground[0], ground[1]
        a = cfg.smoothing
        t_s = stamp_ns / 1e9
        if self._ema is None or set(self._ema) != set(raw):
            self._ema = dict(raw)
        else:
            prev = dict(self._ema)
            if "rad" in prev and cfg.latency_compensation and self._ema_t is not None:
                prev["rad"], prev["m"] = move_line(prev["rad"], prev["m"], self._cmds.motion(self._ema_t, t_s))
            self._ema = {k: a * prev[k] + (1 - a) * v for k, v in raw.items()}
        self._ema_t = t_s
        sm = self._ema

        horizon = 0.0
        if ground is not None:
            h_c, l_c = sm["rad"], sm["m"]
            if self._horizon > 0:
                horizon = self._horizon
                h_c, l_c = move_line(h_c, l_c, self._cmds.motion(t_s, t_s + horizon))
            g = cfg.speed_m_s / cfg.gain_ref_speed_m_s if cfg.gain_ref_speed_m_s > 0 else 1.0
            yaw = g * (cfg.k_heading * h_c + cfg.k_lateral * l_c)
        else:
            yaw = -cfg.k_heading * math.radians(sm["deg"]) - cfg.k_lateral_image * sm["px"] / (w / 2.0)
        yaw = float(np.clip(yaw, -cfg.max_yaw_rate, cfg.max_yaw_rate)) if math.isfinite(yaw) else 0.0

        if conf < cfg.min_confidence:
            status = "degraded"
            reason = "; ".join(x for x in (reason, f"confidence {conf:.2f} below {cfg.min_confidence:.2f}") if x)
        else:
            status = "degraded" if inferred or degraded else "tracking"
        if note:
            reason = "; ".join(x for x in (reason, note) if x)
        if ground is None and intrinsics is not None:
            reason = "; ".join(x for x in (reason, "rows not projectable to the ground; image errors only") if x)
        seen = None
        if row_ends is not None and intr is not None:
            e = cfg.end_of_row
            seen = field_end(rows, row_ends, targets[0], intr, cfg.mount, agree_m=max(e.agree_m, 0.6),
                             max_gap_m=e.max_gap_m, min_confidence=e.min_confidence, reentry_side=e.reentry_side)
        eor = self.end_of_row.update(seen, len(rows), stamp_ns)
        return self._with_end(SteeringEstimate(
            status=status, reason=reason, confidence=conf,
            heading_error_deg=sm["deg"], lateral_offset_px=sm["px"],
            heading_error_rad=sm.get("rad"), lateral_offset_m=sm.get("m"),
            yaw_rate=yaw, tracked=kind, rows_seen=len(rows), stop=False,
            linear_speed=cfg.speed_m_s, stamp_ns=stamp_ns, target_x_bottom=x_bottom,
            target_rows=tuple(targets), horizon_s=horizon,
        ), eor)

    def _no_rows(self, stamp_ns: int, note: str = "", hold: bool = False) -> SteeringEstimate:
        """No rows: yaw 0 at once, the stop after ``stop_after_s``; ``hold``: the confirmed row end is
        so near that the rows have left the view, so the course is held (yaw 0) to the stop point."""
        self._ema, self._last_target_x = None, None  # the own row and spacing survive a short gap
        limit = self.cfg.stop_after_s
        if hold:
            stop, reason = False, "no rows in view past the row end; holding course to the stop point"
        elif self._last_rows_ns is None:
            stop, reason = True, "no rows seen since start"
        else:
            gap = (stamp_ns - self._last_rows_ns) / 1e9
            stop = gap >= limit
            if stop:
                self._forget_target()
            reason = (f"no rows for {gap:.2f} s (stop after {limit:g} s)" if stop
                      else f"no rows for {gap:.2f} s; holding course, stop after {limit:g} s")
        if note:
            reason = f"{reason}: {note}"
        return SteeringEstimate(
            status="no_rows", reason=reason, confidence=0.0, heading_error_deg=None,
            lateral_offset_px=None, heading_error_rad=None, lateral_offset_m=None, yaw_rate=0.0,
            tracked="none", rows_seen=0, stop=stop, linear_speed=0.0 if stop else self.cfg.speed_m_s,
            stamp_ns=stamp_ns,
        )

    def no_camera(self, stamp_ns: int, reason: str) -> SteeringEstimate:
        """The stop command sent when no frames arrive (camera stalled, lost, or unreadable)."""
        self.reset()
        return SteeringEstimate(
            status="no_camera", reason=reason, confidence=0.0, heading_error_deg=None,
            lateral_offset_px=None, heading_error_rad=None, lateral_offset_m=None, yaw_rate=0.0,
            tracked="none", rows_seen=0, stop=True, linear_speed=0.0, stamp_ns=stamp_ns,
        )
