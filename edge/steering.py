"""Rows -> tracked row, heading error, lateral offset and a yaw-rate command.

Tracked target (``SteeringConfig.track``)
    ``centre_row``: the row whose bottom end (``Row.x_bottom``) is nearest the image centre.
    ``centre_lane``: the lane between the nearest row left of the centre and the nearest row
    right of it (their midline); with only one side seen it falls back to ``centre_row``.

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
    With a ground model:  ``yaw = k_heading * heading_error_rad + k_lateral * lateral_offset_m``.
    Image only:           ``yaw = -k_heading * radians(heading_error_deg)
                                 - k_lateral_image * lateral_offset_px / (width / 2)``
    (the image errors have the opposite sign to the ground ones), clipped to ``±max_yaw_rate``.
    Both errors are smoothed by an EMA (weight ``smoothing`` on the previous value) that is
    reset when no rows are seen and when the target jumps by more than
    ``reset_jump_frac`` of the image width (e.g. the nearest row switches).

Safety
    No rows -> status ``no_rows``, yaw rate 0 at once (never delayed by smoothing); once no
    rows have been seen for ``stop_after_s`` (or none since start) the estimate carries
    ``stop=True`` (linear speed 0, yaw rate 0) and ``reason`` says why. ``no_camera`` always
    stops.
"""

from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass
from typing import TYPE_CHECKING, Any

import numpy as np

from edge.config import SteeringConfig

if TYPE_CHECKING:
    from edge.rows import Row
    from edge.source import Intrinsics

STATUSES = ("tracking", "degraded", "no_rows", "no_camera")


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


class SteeringEstimator:
    """Stateful rows -> SteeringEstimate (EMA smoothing, stop timer). One per camera stream."""

    def __init__(self, cfg: SteeringConfig | None = None) -> None:
        self.cfg = cfg or SteeringConfig()
        self._ema: dict[str, float] | None = None
        self._last_rows_ns: int | None = None
        self._last_target_x: float | None = None

    def reset(self) -> None:
        self._ema = None
        self._last_target_x = None

    # -- target selection -------------------------------------------------------------------
    def _select(self, rows: list[Row], width: int) -> tuple[str, list[Row], str]:
        cx = (width - 1) / 2.0
        nearest = min(rows, key=lambda r: abs(r.x_bottom - cx))
        if self.cfg.track == "centre_row":
            return "row", [nearest], ""
        left = [r for r in rows if r.x_bottom <= cx]
        right = [r for r in rows if r.x_bottom > cx]
        if left and right:
            return "lane", [max(left, key=lambda r: r.x_bottom), min(right, key=lambda r: r.x_bottom)], ""
        side = "right" if left else "left"
        return "row", [nearest], f"no row on the {side} of the lane; tracking the nearest row"

    # -- ground geometry ----------------------------------------------------------------------
    def _ground(self, targets: list[Row], all_rows: list[Row], image_size: tuple[int, int],
                intrinsics: Intrinsics) -> tuple[float, float, float] | None:
        """(heading_rad, lateral_m, agreement 0..1) on the ground, or None if not projectable."""
        from edge import camera

        w, h = image_size
        intr = intrinsics
        if (intr.width, intr.height) != (w, h):  # intrinsics of another resolution: rescale
            sx, sy = w / intr.width, h / intr.height
            intr = type(intr)(width=w, height=h, fx=intr.fx * sx, fy=intr.fy * sy,
                              cx=(intr.cx + 0.5) * sx - 0.5, cy=(intr.cy + 0.5) * sy - 0.5)

        def fit(row: Row) -> tuple[float, float] | None:
            try:
                g = camera.row_to_ground_line(_near_points(row, h), intr, self.cfg.mount)
            except camera.CameraError:
                return None
            return g.heading_rad, g.lateral_offset_m

        fits = [fit(r) for r in targets]
        if any(f is None for f in fits):
            return None
        heading = float(np.mean([f[0] for f in fits]))
        lateral = float(np.mean([f[1] for f in fits]))
        others = [f for f in (fit(r) for r in all_rows) if f is not None]
        agreement = 1.0
        if len(others) >= 2:
            spread = float(np.std([f[0] for f in others]))
            agreement = math.exp(-((spread / math.radians(10.0)) ** 2))
        return heading, lateral, agreement

    # -- main entry -----------------------------------------------------------------------------
    def update(self, rows: list[Row], image_size: tuple[int, int], intrinsics: Intrinsics | None = None,
               stamp_ns: int = 0) -> SteeringEstimate:
        """Steering for one frame.

        rows : rows in frame px (any order; rows with a non-finite angle or x_bottom are ignored).
        image_size : (width, height), px.
        intrinsics : camera intrinsics for the ground model (None: image errors only).
        stamp_ns : frame capture time, ns (drives the stop timer).
        """
        cfg = self.cfg
        w, h = int(image_size[0]), int(image_size[1])
        rows = [r for r in rows if math.isfinite(r.x_bottom) and math.isfinite(r.angle_deg)]
        if not rows:
            return self._no_rows(stamp_ns)
        self._last_rows_ns = stamp_ns
        kind, targets, reason = self._select(rows, w)
        angle = float(np.mean([r.angle_deg for r in targets]))
        x_bottom = float(np.mean([r.x_bottom for r in targets]))
        offset_px = x_bottom - (w - 1) / 2.0
        if self._last_target_x is not None and abs(x_bottom - self._last_target_x) > cfg.reset_jump_frac * w:
            self._ema = None  # the target switched rows: do not blend two different rows
        self._last_target_x = x_bottom

        ground = None
        if intrinsics is not None:
            try:
                ground = self._ground(targets, rows, (w, h), intrinsics)
            except (ValueError, ArithmeticError):
                ground = None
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
        if self._ema is None or set(self._ema) != set(raw):
            self._ema = dict(raw)
        else:
            self._ema = {k: a * self._ema[k] + (1 - a) * v for k, v in raw.items()}
        sm = self._ema

        if ground is not None:
            yaw = cfg.k_heading * sm["rad"] + cfg.k_lateral * sm["m"]
        else:
            yaw = -cfg.k_heading * math.radians(sm["deg"]) - cfg.k_lateral_image * sm["px"] / (w / 2.0)
        yaw = float(np.clip(yaw, -cfg.max_yaw_rate, cfg.max_yaw_rate))

        if conf < cfg.min_confidence:
            status = "degraded"
            reason = "; ".join(x for x in (reason, f"confidence {conf:.2f} below {cfg.min_confidence:.2f}") if x)
        else:
            status = "tracking"
        if ground is None and intrinsics is not None:
            reason = "; ".join(x for x in (reason, "rows not projectable to the ground; image errors only") if x)
        return SteeringEstimate(
            status=status, reason=reason, confidence=conf,
            heading_error_deg=sm["deg"], lateral_offset_px=sm["px"],
            heading_error_rad=sm.get("rad"), lateral_offset_m=sm.get("m"),
            yaw_rate=yaw, tracked=kind, rows_seen=len(rows), stop=False,
            linear_speed=cfg.speed_m_s, stamp_ns=stamp_ns, target_x_bottom=x_bottom,
        )

    def _no_rows(self, stamp_ns: int) -> SteeringEstimate:
        self.reset()
        limit = self.cfg.stop_after_s
        if self._last_rows_ns is None:
            stop, reason = True, "no rows seen since start"
        else:
            gap = (stamp_ns - self._last_rows_ns) / 1e9
            stop = gap >= limit
            reason = (f"no rows for {gap:.2f} s (stop after {limit:g} s)" if stop
                      else f"no rows for {gap:.2f} s; holding course, stop after {limit:g} s")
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
